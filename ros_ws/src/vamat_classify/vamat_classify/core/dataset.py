"""Per-modality sample sets, their on-disk cache and object-grouped splits.

A ``ModalityDataset`` holds the raw samples of one modality (images or audio clips, as the
sensors produced them) with the material, object and episode of each. The label set is data:
the materials the samples carry (``classes``), sorted, so a dataset with a seventh material
trains a seven-way classifier. It is saved as one ``.npz`` of arrays plus a JSON index, never as
a pickle. Splits are always by object: a test object contributes no sample to training.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

LOGGER = logging.getLogger(__name__)


class DatasetError(ValueError):
    """A dataset, cache or split request is inconsistent."""


@dataclass
class ModalityDataset:
    """The samples of one modality: raw arrays with their labels and provenance.

    ``inputs[i]`` is an HxWx3 uint8 image (vision, touch) or an (N,) float32 clip in [-1, 1]
    (audio, mono); ``sample_rates_hz[i]`` is 0 for images.
    """

    modality: str
    inputs: list[np.ndarray] = field(default_factory=list)
    materials: list[str] = field(default_factory=list)
    object_ids: list[str] = field(default_factory=list)
    episode_ids: list[str] = field(default_factory=list)
    strategies: list[str] = field(default_factory=list)
    indices: list[int] = field(default_factory=list)
    sample_rates_hz: list[int] = field(default_factory=list)
    categories: list[str] = field(default_factory=list)  # the object's household category ("" if unknown)
    classes: tuple[str, ...] = ()  # the label set, in label order; empty: the materials present, sorted

    def __len__(self) -> int:
        return len(self.inputs)

    def append(self, array: np.ndarray, *, material: str, object_id: str, episode_id: str,
               strategy: str, index: int, sample_rate_hz: int = 0, category: str = "") -> None:
        if not material:
            raise DatasetError(f"sample {episode_id}#{index} has no material")
        if self.classes and material not in self.classes:
            raise DatasetError(f"material {material!r} is not in the label set {list(self.classes)}")
        self.inputs.append(array)
        self.materials.append(material)
        self.object_ids.append(object_id)
        self.episode_ids.append(episode_id)
        self.strategies.append(strategy)
        self.indices.append(int(index))
        self.sample_rates_hz.append(int(sample_rate_hz))
        self.categories.append(category)

    @property
    def label_names(self) -> tuple[str, ...]:
        """The label set: ``classes`` if given, else the materials of the samples, sorted."""
        return self.classes or tuple(sorted(set(self.materials)))

    @property
    def labels(self) -> np.ndarray:
        """Material of every sample as an index into ``label_names``."""
        index = {name: i for i, name in enumerate(self.label_names)}
        return np.array([index[m] for m in self.materials], dtype=np.int64)

    def subset(self, rows: Sequence[int] | np.ndarray) -> ModalityDataset:
        """Return the samples at ``rows``, in that order, with this dataset's label set."""
        out = ModalityDataset(self.modality, classes=self.label_names)
        out.extend_rows(self, rows)
        return out

    def select(self, *, strategy: str | None = None, objects: Sequence[str] | None = None,
               exclude_objects: Sequence[str] = ()) -> ModalityDataset:
        """Return the samples of one strategy (None: all) and of the given objects."""
        keep_objects = None if objects is None else set(objects)
        excluded = set(exclude_objects)
        rows = [i for i in range(len(self))
                if (strategy is None or self.strategies[i] == strategy)
                and (keep_objects is None or self.object_ids[i] in keep_objects)
                and self.object_ids[i] not in excluded]
        return self.subset(rows)

    def extend(self, other: ModalityDataset) -> None:
        """Append ``other``'s samples; the label set grows to the union of both."""
        if other.modality != self.modality:
            raise DatasetError(f"cannot join {other.modality} samples to {self.modality} samples")
        if self.classes or other.classes:
            self.classes = tuple(sorted({*self.label_names, *other.label_names}))
        self.extend_rows(other, range(len(other)))

    def extend_rows(self, other: ModalityDataset, rows: Sequence[int]) -> None:
        for i in rows:
            self.append(other.inputs[i], material=other.materials[i], object_id=other.object_ids[i],
                        episode_id=other.episode_ids[i], strategy=other.strategies[i],
                        index=other.indices[i], sample_rate_hz=other.sample_rates_hz[i],
                        category=other.categories[i])

    def save(self, directory: Path) -> None:
        """Write ``<modality>.npz`` (arrays) and ``<modality>.json`` (index) under ``directory``."""
        directory.mkdir(parents=True, exist_ok=True)
        arrays = {f"x{i:06d}": np.asarray(x) for i, x in enumerate(self.inputs)}
        np.savez(directory / f"{self.modality}.npz", **arrays)
        index = {"modality": self.modality, "count": len(self), "materials": self.materials,
                 "object_ids": self.object_ids, "episode_ids": self.episode_ids,
                 "strategies": self.strategies, "indices": self.indices,
                 "sample_rates_hz": self.sample_rates_hz, "categories": self.categories,
                 "classes": list(self.classes)}
        (directory / f"{self.modality}.json").write_text(json.dumps(index))

    @classmethod
    def load(cls, directory: Path, modality: str) -> ModalityDataset:
        """Read a dataset written by ``save``; arrays are loaded without pickle."""
        index = json.loads((directory / f"{modality}.json").read_text())
        out = cls(modality)
        with np.load(directory / f"{modality}.npz", allow_pickle=False) as arrays:
            out.inputs = [arrays[f"x{i:06d}"] for i in range(index["count"])]
        for key in ("materials", "object_ids", "episode_ids", "strategies", "indices", "sample_rates_hz",
                    "categories"):
            setattr(out, key, list(index[key]))
        out.classes = tuple(index["classes"])
        if len({len(getattr(out, key)) for key in ("inputs", "materials", "object_ids", "categories")}) != 1:
            raise DatasetError(f"cache {directory} is inconsistent")
        return out


@dataclass(frozen=True)
class ObjectSplit:
    """Which objects train, validate and test a model; no object is in two of them."""

    train_objects: tuple[str, ...]
    val_objects: tuple[str, ...]
    test_objects: tuple[str, ...]
    fold: int
    n_splits: int
    seed: int

    def as_dict(self) -> dict:
        return {"train_objects": list(self.train_objects), "val_objects": list(self.val_objects),
                "test_objects": list(self.test_objects), "fold": self.fold,
                "n_splits": self.n_splits, "seed": self.seed}


def stratified_group_folds(object_materials: dict[str, str], n_splits: int, seed: int) -> list[list[str]]:
    """Deal the objects of each material into ``n_splits`` folds, round-robin after a seeded shuffle.

    Every fold gets about the same share of every material (stratified) and each object lands
    in exactly one fold (grouped). Deterministic: objects are sorted before the shuffle, and a
    rotating start fold keeps small materials from piling into fold 0.
    """
    if n_splits < 2:
        raise DatasetError(f"n_splits must be >= 2, got {n_splits}")
    rng = np.random.default_rng(seed)
    folds: list[list[str]] = [[] for _ in range(n_splits)]
    start = 0
    for material in sorted(set(object_materials.values())):
        objects = sorted(o for o, m in object_materials.items() if m == material)
        for k, i in enumerate(rng.permutation(len(objects))):
            folds[(start + k) % n_splits].append(objects[i])
        start = (start + len(objects)) % n_splits
    return [sorted(fold) for fold in folds]


def split_by_object(object_materials: dict[str, str], *, n_splits: int = 5, fold: int = 0,
                    seed: int = 0, validation: bool = True) -> ObjectSplit:
    """Return fold ``fold`` of a stratified grouped k-fold as the test objects.

    With ``validation`` the next fold (cyclically) validates (early stopping, learning curves);
    the rest trains. Without it, the validation set is empty.
    """
    if not 0 <= fold < n_splits:
        raise DatasetError(f"fold must be in [0, {n_splits}), got {fold}")
    folds = stratified_group_folds(object_materials, n_splits, seed)
    val_fold = (fold + 1) % n_splits if validation else None
    train = [o for k, f in enumerate(folds) if k not in (fold, val_fold) for o in f]
    val = folds[val_fold] if val_fold is not None else []
    if not train or not folds[fold]:
        raise DatasetError(f"{len(object_materials)} objects are too few for {n_splits} folds")
    return ObjectSplit(tuple(sorted(train)), tuple(val), tuple(folds[fold]), fold, n_splits, seed)


def label_set(datasets: Iterable[ModalityDataset]) -> tuple[str, ...]:
    """Return the label set of several datasets: every material any of them holds, sorted."""
    return tuple(sorted({name for dataset in datasets for name in dataset.label_names}))


def with_label_set(datasets: Mapping[str, ModalityDataset]) -> dict[str, ModalityDataset]:
    """Give every dataset the joint label set, so that all modalities and the fusion agree on labels."""
    names = label_set(datasets.values())
    for dataset in datasets.values():
        dataset.classes = names
    return dict(datasets)


def object_materials(datasets: Sequence[ModalityDataset]) -> dict[str, str]:
    """Map every object of the datasets to its material; refuse an object with two materials."""
    result: dict[str, str] = {}
    for dataset in datasets:
        for object_id, material in zip(dataset.object_ids, dataset.materials, strict=True):
            if result.setdefault(object_id, material) != material:
                raise DatasetError(f"object {object_id} is labelled {result[object_id]} and {material}")
    return result
