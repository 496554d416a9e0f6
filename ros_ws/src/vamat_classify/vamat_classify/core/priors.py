"""Where a backbone's initial weights come from: scratch, a weights file, or a pretrained prior.

A prior (``scripts/pretrain.py``) is a folder ``<pool>-<key>/`` holding one torchvision state
dict per modality and backbone (``<modality>-<backbone>.pt``, the format ImageNet weights come
in) and ``prior.json``, which says what it was pretrained on (its pool, bags and the world digest
they were recorded in), how (its settings) and on which inputs (each modality's preprocessing).
``--init-weights`` takes either a prior folder or one weights file for every modality.

A prior fits any world whose inputs it was pretrained on: one built in another world is used,
with a warning naming both worlds; one pretrained on another input format is refused
(:func:`fit_prior`).
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

from vamat_classify.core.preprocess import PreprocessConfig
from vamat_common.vocabulary import MODALITIES

LOGGER = logging.getLogger(__name__)

PRIOR_INFO = "prior.json"
WORLD_DIGITS = 12  # worlds are compared and named by this many hex digits of their digest, as bag names
AUGMENTATION_FIELDS = ("time_mask_frames", "freq_mask_bins")  # how a network trains, not what it sees


class PriorError(ValueError):
    """Initial weights cannot be found where they were asked for, or do not fit the networks."""


def prior_weights(folder: Path, modality: str, backbone: str) -> Path:
    """Return the weights file of one modality and backbone in a prior folder."""
    return Path(folder) / f"{modality}-{backbone}.pt"


def weights_file(init: Path | None, modality: str, backbone: str) -> Path | None:
    """Resolve ``--init-weights`` for one network: None (scratch), the file, or the prior's file."""
    if init is None:
        return None
    init = Path(init)
    if init.is_dir():
        path = prior_weights(init, modality, backbone)
        if not path.is_file():
            raise PriorError(f"the prior {init} has no {modality} {backbone} weights ({path.name})")
        return path
    if not init.is_file():
        raise PriorError(f"{init}: no such weights file or prior folder")
    return init


def initialisation_name(init: Path | None) -> str:
    """Name an initialisation for reports: ``scratch``, ``prior <pool>-<key>`` or ``weights <file>``."""
    if init is None:
        return "scratch"
    init = Path(init)
    if init.is_dir() or (init.parent / PRIOR_INFO).is_file():
        folder = init if init.is_dir() else init.parent
        return f"prior {folder.name}"
    return f"weights {init.name}"


def prior_info(folder: Path) -> dict:
    """Return a prior's ``prior.json``."""
    path = Path(folder) / PRIOR_INFO
    if not path.is_file():
        raise PriorError(f"{folder} is not a prior (no {PRIOR_INFO})")
    return json.loads(path.read_text())


def input_format(preprocessing: Mapping) -> dict:
    """Return the fields of a preprocessing (``PreprocessConfig.as_dict``) that decide a network's input."""
    return {key: value for key, value in preprocessing.items() if key not in AUGMENTATION_FIELDS}


def recorded_format(info: Mapping, modality: str) -> dict:
    """Return the input format a prior's ``modality`` was pretrained on.

    Priors written before ``prior.json`` recorded each modality's preprocessing used the
    defaults of their ``input_size`` setting.
    """
    entry = info.get("modalities", {}).get(modality, {})
    if "preprocessing" in entry:
        return input_format(entry["preprocessing"])
    return input_format(PreprocessConfig.for_size(modality, info["settings"]["input_size"]).as_dict())


def prior_world(info: Mapping) -> str | None:
    """Return the world digest (``WORLD_DIGITS`` hex digits) a prior was built in; None if unknown.

    Priors written before ``prior.json`` recorded it name it in their pool's one merged bag,
    ``<pool>-<digest>``.
    """
    source = info.get("source", {})
    if source.get("world"):
        return str(source["world"])[:WORLD_DIGITS]
    bags = source.get("bags") or []
    if not source.get("pool") or len(bags) != 1:
        return None
    found = re.fullmatch(rf".+-([0-9a-f]{{{WORLD_DIGITS}}})", Path(bags[0]).name)
    return found.group(1) if found else None


def check_format(folder: Path, info: Mapping, modality: str, input_size: str) -> None:
    """Refuse (``PriorError``) a prior whose ``modality`` was pretrained on inputs of another format."""
    expected = input_format(PreprocessConfig.for_size(modality, input_size).as_dict())
    pretrained = recorded_format(info, modality)
    differing = sorted(k for k in expected.keys() | pretrained.keys() if expected.get(k) != pretrained.get(k))
    if differing:
        what = ", ".join(f"{key} {pretrained.get(key)}, not {expected.get(key)}" for key in differing)
        raise PriorError(
            f"the prior {folder} was pretrained on other {modality} inputs than networks of input size "
            f"{input_size} take ({what}); pretrain one with --input-size {input_size}"
        )


def fit_prior(folder: Path, *, input_size: str | None, modalities: Sequence[str] = MODALITIES,
              backbone: str = "resnet18", world: str | None = None) -> dict:
    """Check that a prior fits networks of ``input_size`` and return its info.

    The prior must hold ``backbone`` weights for every one of ``modalities``, pretrained on the
    input format those networks take (``PriorError`` otherwise, naming what differs; ``input_size``
    None: not checked). Its world does not matter: one built in another world than ``world`` (this
    world's digest, when known) is used, and a warning names both.
    """
    folder = Path(folder)
    info = prior_info(folder)
    for modality in modalities:
        weights_file(folder, modality, backbone)
        if input_size is not None:
            check_format(folder, info, modality, input_size)
    built = prior_world(info)
    if world and built and built != world[:WORLD_DIGITS]:
        LOGGER.warning("the prior %s was built in world %s, not in this world %s; using it (its inputs fit)",
                       folder.name, built, world[:WORLD_DIGITS])
    return info
