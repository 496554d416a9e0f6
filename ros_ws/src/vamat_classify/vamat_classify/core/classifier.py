"""A trained material recogniser ready to use: its scorer, labels and calibration from a checkpoint.

Every recogniser kind (``recognisers``) scores raw samples the same way: (N, labels)
log-probabilities and an (N, D) embedding, the feature the fusion concatenates. A network
scores its preprocessed input; a feature model the hand-made features (``signal_baseline``) of
the raw sample; a hybrid the network's embedding beside the features. ``MaterialClassifier``
calibrates the scores and votes the same way for all of them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import torch

from vamat_classify.core import calibration as calibration_math
from vamat_classify.core.feature_models import FeatureModel
from vamat_classify.core.models import MaterialNet
from vamat_classify.core.preprocess import PreprocessConfig, Preprocessor
from vamat_classify.core.signal_baseline import sample_features


@dataclass(frozen=True)
class Prediction:
    """A classifier's output for one sample."""

    probabilities: np.ndarray  # softmax per label, float32
    embedding: np.ndarray  # the feature the fusion concatenates, float32
    predicted: int  # index of the most probable label


class Scorer(Protocol):
    embedding_dim: int

    def score(self, raws: Sequence[np.ndarray], rates: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """Return (N, labels) log-probabilities and (N, embedding_dim) embeddings of raw samples."""


class NetworkScorer:
    """A ``MaterialNet`` on the preprocessed sample: its log-softmax and its pooled backbone feature."""

    def __init__(self, model: MaterialNet, preprocess: PreprocessConfig, device: str = "cpu") -> None:
        self.model = model.to(device).eval()
        self.preprocessor = Preprocessor(preprocess, augment=False)
        self.embedding_dim = model.embedding_dim
        self.device = device

    def score(self, raws: Sequence[np.ndarray], rates: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        batch = torch.stack([self.preprocessor(raw, rate) for raw, rate in zip(raws, rates, strict=True)])
        with torch.no_grad():
            features = self.model.embed(batch.to(self.device, memory_format=torch.channels_last))
            log_p = torch.log_softmax(self.model.head(features), dim=1)
        return log_p.cpu().numpy().astype(np.float64), features.cpu().numpy().astype(np.float32)


class FeatureScorer:
    """A feature model on the sample's hand-made features; its embedding is them, standardised."""

    def __init__(self, model: FeatureModel, modality: str, network: NetworkScorer | None = None) -> None:
        self.model = model
        self.modality = modality
        self.network = network  # a hybrid's: its embedding goes beside the features
        self.embedding_dim = len(model.mean)

    def features(self, raws: Sequence[np.ndarray], rates: Sequence[int]) -> np.ndarray:
        pairs = zip(raws, rates, strict=True)
        hand = np.stack([sample_features(self.modality, raw, rate) for raw, rate in pairs])
        if self.network is None:
            return hand
        return np.hstack([self.network.score(raws, rates)[1], hand])

    def score(self, raws: Sequence[np.ndarray], rates: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        features = self.features(raws, rates)
        return self.model.predict_log_proba(features), self.model.standardise(features)


class MaterialClassifier:
    """Classify raw samples of one modality as the checkpoint's training did.

    ``calibration`` is the checkpoint's (``experiment.calibrate``): its temperature divides the
    log-probabilities, so the probabilities are calibrated; without one T is 1.
    """

    def __init__(self, scorer: Scorer, modality: str, labels: Sequence[str], model_id: str,
                 calibration: dict | None = None, kind: str = "paper") -> None:
        self.scorer = scorer
        self.calibration = dict(calibration or {})
        self.temperature = float(self.calibration.get("temperature", 1.0))
        self.labels = tuple(labels)
        self.modality = modality
        self.model_id = model_id
        self.kind = kind

    @property
    def embedding_dim(self) -> int:
        return self.scorer.embedding_dim

    @classmethod
    def from_checkpoint(cls, payload: dict[str, Any], device: str = "cpu") -> MaterialClassifier:
        """Build from a payload returned by ``vamat_classify.checkpoint.load_checkpoint``, of any kind."""
        from vamat_classify.core.recognisers import scorer_from_checkpoint

        modality = payload["modality"]
        kind = payload.get("recogniser", "paper")
        model_id = payload["config"].get("model_id") or f"{payload['backbone']}-{modality}"
        return cls(scorer_from_checkpoint(payload, device), modality, payload["labels"], model_id,
                   payload.get("calibration"), kind)

    def classify(self, raw: np.ndarray, sample_rate_hz: int = 0) -> Prediction:
        return self.classify_batch([raw], [sample_rate_hz])[0]

    def classify_batch(self, raws: Sequence[np.ndarray], sample_rates_hz: Sequence[int],
                       batch_size: int = 32) -> list[Prediction]:
        """Classify many samples, ``batch_size`` at a time."""
        out: list[Prediction] = []
        for start in range(0, len(raws), batch_size):
            chunk = slice(start, start + batch_size)
            log_p, embeddings = self.scorer.score(raws[chunk], sample_rates_hz[chunk])
            probabilities = calibration_math.apply_temperature(log_p, self.temperature)
            for p, e in zip(probabilities, embeddings, strict=True):
                out.append(Prediction(p.astype(np.float32), e.astype(np.float32), int(np.argmax(p))))
        return out
