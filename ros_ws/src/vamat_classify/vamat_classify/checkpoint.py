"""Save and load vamat checkpoints: the one loader every node and script uses.

A checkpoint is a plain dict of tensors, strings, numbers, lists and dicts saved with
``torch.save``; it loads with ``torch.load(weights_only=True)``, whose unpickler builds only
those types, so a file that carries code (a crafted pickle) is refused and nothing in it runs.
A loaded file must also carry vamat's format tag, a known version and every field its kind
needs; a truncated file, a plain pickle or another project's model is refused with a
``CheckpointError`` that says why.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path
from typing import Any

import torch

FORMAT = "vamat.checkpoint"
VERSION = 1
#: Fields every checkpoint of a kind must hold, with their types.
REQUIRED: dict[str, dict[str, type | tuple[type, ...]]] = {
    "classifier": {"modality": str, "backbone": str, "preprocessing": dict, "embedding_dim": int},
    "fusion": {"modalities": list, "embedding_dims": list, "hidden_dim": int},
}
COMMON: dict[str, type | tuple[type, ...]] = {
    "format": str, "version": int, "kind": str, "labels": list, "model_state": dict,
    "config": dict, "metrics": dict, "split": dict,
}
HOW_TO_TRAIN = ("train one with `python3 scripts/train.py --bag <bag> --modality <vision|touch|audio>` "
                "and pass its checkpoint.pt")


class CheckpointError(RuntimeError):
    """A file is not a usable vamat checkpoint."""


def save_checkpoint(path: Path, kind: str, **fields: Any) -> Path:
    """Write a checkpoint of ``kind`` with vamat's format tag; check it before writing."""
    payload = plain({"format": FORMAT, "version": VERSION, "kind": kind, **fields})
    validate(payload, source=str(path))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(payload, path)
    return path


def plain(value: Any) -> Any:
    """Return ``value`` with every string a plain ``str``: a vocabulary word (a str enum) would
    pickle as its class, which a ``weights_only`` load refuses."""
    if isinstance(value, dict):
        return {plain(key): plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(plain(item) for item in value)
    return str(value) if isinstance(value, str) else value


def load_checkpoint(path: Path | str, kind: str | None = None) -> dict[str, Any]:
    """Load a vamat checkpoint safely, refusing anything else with a ``CheckpointError``."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist; {HOW_TO_TRAIN}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        raise CheckpointError(f"{path} holds objects a checkpoint may not hold (refused unread): "
                              f"{str(error).splitlines()[0]}") from error
    except (RuntimeError, EOFError, OSError, ValueError, zipfile.BadZipFile) as error:
        detail = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise CheckpointError(f"{path} is not a readable checkpoint (truncated or not torch): "
                              f"{detail}") from error
    validate(payload, source=str(path))
    if kind is not None and payload["kind"] != kind:
        raise CheckpointError(f"{path} is a {payload['kind']} checkpoint, expected {kind}")
    return payload


def validate_recogniser(payload: dict, source: str) -> None:
    """Refuse a classifier of an unknown recogniser kind, or one without what its kind needs."""
    from vamat_classify.core.recognisers import KINDS

    name = payload.get("recogniser", "paper")  # written before the kinds existed: a paper network
    if name not in KINDS:
        raise CheckpointError(f"{source} has unknown recogniser kind {name!r}; known: {list(KINDS)}")
    form = KINDS[name].form
    if form != "features" and not payload["model_state"]:
        raise CheckpointError(f"{source} is a {name} recogniser without network weights")
    has_features = bool(payload.get("feature_state")) and isinstance(payload.get("feature_family"), str)
    if form != "network" and not has_features:
        raise CheckpointError(f"{source} is a {name} recogniser without its feature model")


def validate(payload: Any, source: str) -> None:
    """Refuse a payload that is not a complete vamat checkpoint of a known kind."""
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{source} is not a vamat checkpoint (no {FORMAT!r} format tag)")
    if payload.get("version") != VERSION:
        raise CheckpointError(f"{source} has checkpoint version {payload.get('version')!r}, "
                              f"this vamat reads {VERSION}")
    kind = payload.get("kind")
    if kind not in REQUIRED:
        raise CheckpointError(f"{source} has unknown kind {kind!r}; known: {list(REQUIRED)}")
    for key, expected in {**COMMON, **REQUIRED[kind]}.items():
        if not isinstance(payload.get(key), expected):
            raise CheckpointError(f"{source} lacks field {key!r} of a {kind} checkpoint")
    for field in ("model_state", "feature_state"):
        state = payload.get(field, {})
        if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
            raise CheckpointError(f"{source} has a {field} that is not a tensor dict")
    if kind == "classifier":
        validate_recogniser(payload, source)
    if not payload["labels"] or not all(isinstance(label, str) for label in payload["labels"]):
        raise CheckpointError(f"{source} has no material labels")
