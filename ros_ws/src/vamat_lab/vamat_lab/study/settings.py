"""What decides a study's numbers once its samples are fixed, and the names of its models.

The settings are stored beside the study's results and, with ``stable_digest``, name its work
folder and seed its tasks and draws: the same on any machine and in any process, so that a
resumed study ends with the same numbers as one that ran through.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path

from vamat_classify.core.dataset import DatasetError
from vamat_classify.core.models import BACKBONES
from vamat_classify.core.preprocess import INPUT_SIZES
from vamat_classify.core.priors import PRIOR_INFO
from vamat_classify.core.protocols import PROTOCOLS
from vamat_classify.core.recognisers import SELECTED, candidates
from vamat_common.vocabulary import MODALITIES

BASELINE = "baseline"  # the model name of the signal baseline in results
FUSION = "fusion"  # the modality name of fused results


@dataclass(frozen=True)
class StudySettings:
    """What decides a study's numbers once its samples are fixed; stored beside its results."""

    folds: int = 5  # k of both protocols' k-fold
    epochs: int = 6  # training epochs of the paper's recipe (touch stops early)
    tuned_epochs: int = 12  # epochs of the tuned recipe
    batch_size: int = 16
    input_size: str = "cpu"  # one of preprocess.INPUT_SIZES: "cpu" 112 px, "224" the paper's, "64" smoke runs
    backbones: tuple[str, ...] = ("resnet18",)  # first: the one of Tables 2, 4-6
    fusion_epochs: int = 60
    seed: int = 0  # seeds the folds, every network, the fusion and the voting draws
    protocols: tuple[str, ...] = PROTOCOLS
    strategies: tuple[str, ...] = ("attention", "random")
    prior: str = ""  # a prior folder (scripts/pretrain.py): the prior kinds run from it
    device: str = "cpu"

    def validate(self) -> StudySettings:
        if self.folds < 2:
            raise DatasetError(f"a study needs at least 2 folds, got {self.folds}")
        if min(self.epochs, self.tuned_epochs, self.fusion_epochs, self.batch_size) < 1:
            raise DatasetError("epochs, fusion epochs and batch size must be positive")
        if self.input_size not in INPUT_SIZES:
            raise DatasetError(f"unknown input size {self.input_size!r}; known: {list(INPUT_SIZES)}")
        for name, values, known in (
            ("backbone", self.backbones, BACKBONES),
            ("protocol", self.protocols, PROTOCOLS),
        ):
            unknown = [v for v in values if v not in known]
            if unknown or not values:
                raise DatasetError(f"unknown or no {name}s {unknown}; known: {list(known)}")
        if self.prior and not (Path(self.prior) / PRIOR_INFO).is_file():
            raise DatasetError(f"{self.prior} is not a prior folder (no {PRIOR_INFO})")
        return self

    @property
    def kinds(self) -> tuple[str, ...]:
        """The recogniser kinds of every fold besides the paper's networks (prior ones with a prior)."""
        return tuple(k for k in candidates(bool(self.prior)) if k != "paper")

    @property
    def models(self) -> tuple[str, ...]:
        """Every fold's results: the paper's network per backbone, the other kinds, the selected one."""
        return (*self.backbones, *self.kinds, SELECTED)

    @property
    def fused_models(self) -> tuple[str, ...]:
        """The models whose three modalities are also fused: the paper's networks and the selected ones."""
        return (*self.backbones, SELECTED)

    def modalities_of(self, model: str) -> tuple[str, ...]:
        """The modalities ``model`` has results of: the three, and the fusion where it is fused."""
        fused = model in (*self.fused_models, BASELINE)
        return (*MODALITIES, *((FUSION,) if fused else ()))

    def as_dict(self) -> dict:
        return {
            key: list(value) if isinstance(value, tuple) else value
            for key, value in asdict(self).items()
            if key != "device"
        }


def prior_model(model: str) -> str:
    """Return the model name of the kind ``model`` started from the study's prior (``prior_tuned``)."""
    return f"prior_{model}"


def stable_digest(*parts: object) -> str:
    """Return a sha256 hex digest of values (the same on any machine and in any process)."""
    return hashlib.sha256("/".join(str(part) for part in parts).encode()).hexdigest()
