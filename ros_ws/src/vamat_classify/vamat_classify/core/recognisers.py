"""The recogniser kinds every modality may ship, how each trains, and the choice among them.

A kind is a registered way to recognise a material from one sample: a network with the paper's
recipe or with the from-scratch one, the pool prior fine-tuned or frozen with a linear head,
hand-made features, or a hybrid of a network's embedding and the features. Training, the study,
evaluation and the classifier node all take any kind by its name; a checkpoint names its kind
(``recogniser``), so a node builds its scorer from the file alone. ``select`` chooses among the
trained candidates on validation objects only: a fold's test objects never take part.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from vamat_classify.core.classifier import FeatureScorer, MaterialClassifier, NetworkScorer
from vamat_classify.core.dataset import DatasetError, ModalityDataset
from vamat_classify.core.feature_models import FeatureModel, best_feature_model
from vamat_classify.core.models import MaterialNet
from vamat_classify.core.preprocess import PreprocessConfig
from vamat_classify.core.priors import initialisation_name, weights_file
from vamat_classify.core.training import EpochStats, recipe, tuned_recipe


@dataclass(frozen=True)
class RecogniserKind:
    name: str
    form: str  # "network", "features" or "hybrid": what its checkpoint holds and how it scores
    summary: str
    needs_prior: bool = False


KINDS: dict[str, RecogniserKind] = {
    kind.name: kind
    for kind in (
        RecogniserKind("paper", "network", "the paper's recipe (Adam 1e-4 / SGD 1e-3, StepLR), from scratch"),
        RecogniserKind(
            "tuned",
            "network",
            "from scratch: AdamW 1e-3, one-cycle, label smoothing 0.1, "
            "geometric augmentation, 12 epochs, 64 px images",
        ),
        RecogniserKind("prior_tuned", "network", "the pool prior, fine-tuned with the tuned recipe", True),
        RecogniserKind("prior_linear", "network", "the pool prior frozen, a linear head", True),
        RecogniserKind(
            "features",
            "features",
            "hand-made features, the better of logistic regression and extra trees on validation objects",
        ),
        RecogniserKind("hybrid", "hybrid", "the tuned network's embedding beside the hand-made features"),
    )
}
#: The candidates trained where no prior exists, in the order they train (``hybrid`` needs ``tuned``).
CANDIDATES: tuple[str, ...] = ("paper", "tuned", "features", "hybrid")
PRIOR_CANDIDATES: tuple[str, ...] = ("prior_tuned", "prior_linear")
SELECTED = "selected"  # the result name of the candidate the validation objects chose
#: The tuned recipe sees images at 64 px: colour and coarse texture survive, training is 3x faster.
TUNED_IMAGE_SIZE = "64"


def candidates(has_prior: bool) -> tuple[str, ...]:
    return (*CANDIDATES, *(PRIOR_CANDIDATES if has_prior else ()))


@dataclass(frozen=True)
class RecogniserSpec:
    """What a recogniser's training needs beyond its samples."""

    backbone: str = "resnet18"
    input_size: str = "cpu"
    epochs: int = 6  # the paper recipe's
    tuned_epochs: int = 12  # the tuned recipe's epochs
    batch_size: int = 16
    seed: int = 0
    prior: Path | None = None
    device: str = "cpu"
    prepared_cache: Path | None = None  # where networks' prepared inputs are kept (``tensor_cache``)


@dataclass
class TrainedRecogniser:
    """A trained candidate, uncalibrated: its classifier, checkpoint fields and metrics."""

    kind: str
    classifier: MaterialClassifier
    fields: dict[str, Any]  # the checkpoint's recogniser, backbone, preprocessing, states, config
    metrics: dict[str, Any]


def kind_of(name: str) -> RecogniserKind:
    if name not in KINDS:
        raise DatasetError(f"unknown recogniser kind {name!r}; known: {list(KINDS)}")
    return KINDS[name]


def network_config(kind: str, modality: str, spec: RecogniserSpec):
    """The training recipe and preprocessing of a network kind."""
    if kind == "paper":
        config = recipe(
            modality, backbone=spec.backbone, epochs=spec.epochs, batch_size=spec.batch_size, seed=spec.seed
        )
        return config, PreprocessConfig.for_size(modality, spec.input_size)
    config = tuned_recipe(
        modality, backbone=spec.backbone, epochs=spec.tuned_epochs, batch_size=spec.batch_size, seed=spec.seed
    )
    if kind == "prior_linear":
        config = replace(config, freeze_backbone=True, lr=3e-3, weight_decay=0.0)
    size = TUNED_IMAGE_SIZE if modality != "audio" else spec.input_size
    return config, PreprocessConfig.for_size(modality, size)


def train_network_kind(
    kind: str,
    parts: Mapping[str, ModalityDataset],
    spec: RecogniserSpec,
    on_epoch: Callable[[EpochStats], None] | None = None,
) -> TrainedRecogniser:
    from vamat_classify.core.experiment import train_network

    modality = parts["train"].modality
    config, preprocess = network_config(kind, modality, spec)
    weights = weights_file(spec.prior, modality, spec.backbone) if kind_of(kind).needs_prior else None
    if kind_of(kind).needs_prior and weights is None:
        raise DatasetError(f"the {kind} recogniser needs a prior")
    model, metrics = train_network(
        parts, config, preprocess, init_weights=weights, device=spec.device, on_epoch=on_epoch,
        cache_dir=spec.prepared_cache,
    )
    model_id = f"{kind}-{spec.backbone}-{modality}-s{spec.seed}"
    classifier = MaterialClassifier(
        NetworkScorer(model, preprocess, spec.device),
        modality,
        parts["train"].label_names,
        model_id,
        kind=kind,
    )
    fields = {
        "recogniser": kind,
        "backbone": spec.backbone,
        "embedding_dim": model.embedding_dim,
        "preprocessing": preprocess.as_dict(),
        "config": {
            **config.as_dict(),
            "model_id": model_id,
            "init_weights": str(weights or ""),
            "initialisation": initialisation_name(weights),
        },
        "model_state": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
    }
    return TrainedRecogniser(kind, classifier, fields, metrics)


def train_feature_kind(
    kind: str,
    parts: Mapping[str, ModalityDataset],
    features: Mapping[str, np.ndarray],
    spec: RecogniserSpec,
    base: TrainedRecogniser | None = None,
) -> TrainedRecogniser:
    """Fit ``features`` (hand features only) or ``hybrid`` (``base``'s embedding beside them)."""
    modality, n_labels = parts["train"].modality, len(parts["train"].label_names)
    network = None
    if kind == "hybrid":
        if base is None or not isinstance(base.classifier.scorer, NetworkScorer):
            raise DatasetError("the hybrid recogniser needs a trained network (the tuned one)")
        network = base.classifier.scorer
    started = time.perf_counter()
    inputs = {part: joined_features(network, parts[part], features[part]) for part in ("train", "val")}
    model, scores = best_feature_model(
        (inputs["train"], parts["train"].labels), (inputs["val"], parts["val"].labels), n_labels, spec.seed
    )
    model_id = f"{kind}-{model.family}-{modality}-s{spec.seed}"
    classifier = MaterialClassifier(
        FeatureScorer(model, modality, network), modality, parts["train"].label_names, model_id, kind=kind
    )
    fields = {
        "recogniser": kind,
        "feature_family": model.family,
        "feature_state": model.state(),
        "backbone": base.fields["backbone"] if network else "",
        "embedding_dim": len(model.mean),
        "preprocessing": (base.fields["preprocessing"] if network else PreprocessConfig(modality).as_dict()),
        "config": {
            "model_id": model_id,
            "seed": spec.seed,
            "family": model.family,
            **({"network": base.fields["config"]} if network else {}),
        },
        "model_state": base.fields["model_state"] if network else {},
    }
    metrics = {
        "train_time_s": time.perf_counter() - started,
        **scores,
        "samples": {k: len(v) for k, v in parts.items()},
    }
    return TrainedRecogniser(kind, classifier, fields, metrics)


def joined_features(network: NetworkScorer | None, data: ModalityDataset, hand: np.ndarray) -> np.ndarray:
    """The features a feature model sees: the hand-made ones, after a hybrid's network embedding."""
    if network is None or not len(data):
        return hand if network is None else np.zeros((0, network.embedding_dim + hand.shape[1]), np.float32)
    return np.hstack([network.score(data.inputs, data.sample_rates_hz)[1], hand])


def train_candidates(
    kinds: Sequence[str],
    parts: Mapping[str, ModalityDataset],
    features: Mapping[str, np.ndarray],
    spec: RecogniserSpec,
    on_epoch: Callable[[str, EpochStats], None] | None = None,
) -> dict[str, TrainedRecogniser]:
    """Train every kind of ``kinds`` on ``parts["train"]`` (networks stop on ``parts["val"]``).

    A hybrid asked for without ``tuned`` trains the tuned network it builds on, which is no candidate then.
    """
    trained: dict[str, TrainedRecogniser] = {}

    def network(kind: str) -> TrainedRecogniser:
        hook = (lambda stats: on_epoch(kind, stats)) if on_epoch else None
        return train_network_kind(kind, parts, spec, hook)

    for kind in kinds:
        if kind_of(kind).form == "network":
            trained[kind] = network(kind)
        else:
            base = trained.get("tuned") or (network("tuned") if kind == "hybrid" else None)
            trained[kind] = train_feature_kind(kind, parts, features, spec, base)
    return trained


def select(val_accuracy: Mapping[str, float]) -> str:
    """The kind with the highest validation accuracy; ties go to the earlier candidate (the cheaper)."""
    if not val_accuracy:
        raise DatasetError("no candidate to select from")
    finite = {k: (v if np.isfinite(v) else -1.0) for k, v in val_accuracy.items()}
    return max(finite, key=lambda k: (finite[k], -list(finite).index(k)))


def scorer_from_checkpoint(payload: Mapping[str, Any], device: str = "cpu"):
    """Build the scorer a checkpoint's kind names (an older checkpoint without one is a paper network)."""
    kind = kind_of(payload.get("recogniser", "paper"))
    network = None
    if kind.form != "features":
        preprocess = PreprocessConfig.from_dict(payload["preprocessing"])
        model = MaterialNet(payload["backbone"], len(payload["labels"]), preprocess.in_channels)
        model.load_state_dict(payload["model_state"])
        network = NetworkScorer(model, preprocess, device)
    if kind.form == "network":
        return network
    model = FeatureModel.from_state(
        payload["feature_family"], len(payload["labels"]), payload["feature_state"]
    )
    return FeatureScorer(model, payload["modality"], network)


def recogniser_name(payload: Mapping[str, Any]) -> str:
    """Name a checkpoint's recogniser for reports: its kind, and its backbone or feature model."""
    kind = payload.get("recogniser", "paper")
    detail = [payload.get("backbone", ""), payload.get("feature_family", "")]
    return f"{kind} ({' + '.join(d for d in detail if d)})"


def spec_dict(spec: RecogniserSpec) -> dict:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(spec).items()}
