"""Where a backbone's initial weights come from: scratch, a weights file, or a pretrained prior.

A prior (``scripts/pretrain.py``) is a folder ``<pool>-<key>/`` holding one torchvision state
dict per modality and backbone (``<modality>-<backbone>.pt``, the format ImageNet weights come
in) and ``prior.json``, which says what it was pretrained on and how. ``--init-weights`` takes
either a prior folder or one weights file for every modality.
"""

from __future__ import annotations

import json
from pathlib import Path

PRIOR_INFO = "prior.json"


class PriorError(ValueError):
    """Initial weights cannot be found where they were asked for."""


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
