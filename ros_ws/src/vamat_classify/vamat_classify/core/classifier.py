"""A trained material classifier ready to use: model, preprocessing and labels from a checkpoint."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from vamat_classify.core.models import MaterialNet
from vamat_classify.core.preprocess import PreprocessConfig, Preprocessor


@dataclass(frozen=True)
class Prediction:
    """A classifier's output for one sample."""

    probabilities: np.ndarray  # softmax per label, float32
    embedding: np.ndarray  # pooled backbone feature, float32
    predicted: int  # index of the most probable label


class MaterialClassifier:
    """Classify raw samples of one modality as the checkpoint's training did.

    ``calibration`` is the checkpoint's (``experiment.calibrate``): its temperature divides the
    logits, so the probabilities are calibrated; without one (an older checkpoint) T is 1.
    """

    def __init__(self, model: MaterialNet, preprocess: PreprocessConfig, labels: Sequence[str],
                 model_id: str, device: str = "cpu", calibration: dict | None = None) -> None:
        self.model = model.to(device).eval()
        self.calibration = dict(calibration or {})
        self.temperature = float(self.calibration.get("temperature", 1.0))
        self.preprocessor = Preprocessor(preprocess, augment=False)
        self.labels = tuple(labels)
        self.modality = preprocess.modality
        self.model_id = model_id
        self.device = device

    @classmethod
    def from_checkpoint(cls, payload: dict[str, Any], device: str = "cpu") -> MaterialClassifier:
        """Build from a payload returned by ``vamat_classify.checkpoint.load_checkpoint``."""
        preprocess = PreprocessConfig.from_dict(payload["preprocessing"])
        model = MaterialNet(payload["backbone"], len(payload["labels"]), preprocess.in_channels)
        model.load_state_dict(payload["model_state"])
        model_id = payload["config"].get("model_id") or f"{payload['backbone']}-{preprocess.modality}"
        return cls(model, preprocess, payload["labels"], model_id, device, payload.get("calibration"))

    def classify(self, raw: np.ndarray, sample_rate_hz: int = 0) -> Prediction:
        return self.classify_batch([raw], [sample_rate_hz])[0]

    def classify_batch(self, raws: Sequence[np.ndarray], sample_rates_hz: Sequence[int],
                       batch_size: int = 32) -> list[Prediction]:
        """Classify many samples, ``batch_size`` at a time."""
        out: list[Prediction] = []
        for start in range(0, len(raws), batch_size):
            chunk = slice(start, start + batch_size)
            batch = torch.stack([self.preprocessor(raw, rate) for raw, rate in
                                 zip(raws[chunk], sample_rates_hz[chunk], strict=True)])
            probabilities, embeddings = self.model.predict(batch.to(self.device), self.temperature)
            for p, e in zip(probabilities.cpu().numpy(), embeddings.cpu().numpy(), strict=True):
                out.append(Prediction(p.astype(np.float32), e.astype(np.float32), int(np.argmax(p))))
        return out
