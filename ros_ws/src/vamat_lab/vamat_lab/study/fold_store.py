"""Where a study keeps what each fold task produced, so that an interrupted study resumes.

A task's arrays are written first, its info after; the info file marks the task complete, and
each file is written under a temporary name and moved into place, so that a task killed while
writing is run again instead of read half-written.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class TaskKey:
    """One unit of resumable work: a model of one modality on one fold."""

    protocol: str
    strategy: str
    fold: int
    modality: str  # vision, touch, audio or fusion
    model: str  # a backbone name or BASELINE

    @property
    def name(self) -> str:
        return f"{self.protocol}/{self.strategy}/fold{self.fold}/{self.modality}-{self.model}"


class FoldStore:
    """Task results on disk: ``<key>.npz`` (arrays), then ``<key>.json`` (info), which marks completion."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    def _paths(self, key: TaskKey) -> tuple[Path, Path]:
        base = self.root / key.name
        return base.with_suffix(".npz"), base.with_suffix(".json")

    def has(self, key: TaskKey) -> bool:
        return self._paths(key)[1].is_file()

    def save(self, key: TaskKey, arrays: Mapping[str, np.ndarray], info: dict) -> None:
        arrays_path, info_path = self._paths(key)
        arrays_path.parent.mkdir(parents=True, exist_ok=True)
        for path, write in (
            (arrays_path, lambda s: np.savez(s, **arrays)),
            (info_path, lambda s: s.write(json.dumps(info).encode())),
        ):
            partial = path.with_name(path.name + ".partial")
            with partial.open("wb") as stream:
                write(stream)
            os.replace(partial, path)

    def load(self, key: TaskKey) -> tuple[dict[str, np.ndarray], dict]:
        arrays_path, info_path = self._paths(key)
        with np.load(arrays_path, allow_pickle=False) as arrays:
            loaded = {name: arrays[name] for name in arrays.files}
        return loaded, json.loads(info_path.read_text())
