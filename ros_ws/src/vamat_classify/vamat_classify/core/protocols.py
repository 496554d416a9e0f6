"""The study's two evaluation protocols as k-fold assignments of samples.

- **by object** (the primary one): stratified grouped k-fold over objects. A test object gives
  no sample to training, so the accuracy measures recognising the material of an unseen object.
- **by sample** (what a random split of the samples, as the paper's likely is, measures):
  stratified k-fold over the samples themselves, so the other samples of a test object may be
  in training; the accuracy measures recognising an object seen before, not a material.

In both, fold ``f`` tests, fold ``f + 1`` (cyclically) validates for early stopping when there
are at least three folds, and the rest trains; with two folds there is no validation fold.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from sklearn.model_selection import StratifiedKFold

from vamat_classify.core.dataset import DatasetError, ModalityDataset, stratified_group_folds

PROTOCOLS: tuple[str, ...] = ("by_object", "by_sample")


def sample_key(dataset: ModalityDataset, row: int) -> str:
    """Name one sample stably across runs: its episode and its index in the episode."""
    return f"{dataset.episode_ids[row]}#{dataset.indices[row]}"


@dataclass(frozen=True)
class FoldParts:
    """Rows of one dataset that train, validate and test one fold."""

    train: np.ndarray
    val: np.ndarray
    test: np.ndarray


def fold_roles(n_splits: int, fold: int) -> tuple[int, int | None]:
    """Return (test fold, validation fold or None) of fold ``fold``."""
    if not 0 <= fold < n_splits:
        raise DatasetError(f"fold must be in [0, {n_splits}), got {fold}")
    return fold, ((fold + 1) % n_splits if n_splits >= 3 else None)


def object_folds(object_materials: dict[str, str], n_splits: int, seed: int) -> list[list[str]]:
    """Assign every object to one fold, stratified by material (the by-object protocol)."""
    folds = stratified_group_folds(object_materials, n_splits, seed)
    if any(not fold for fold in folds):
        raise DatasetError(f"{len(object_materials)} objects are too few for {n_splits} folds")
    return folds


def sample_folds(dataset: ModalityDataset, n_splits: int, seed: int) -> list[list[str]]:
    """Assign every sample (by ``sample_key``) to one fold, stratified by material (by-sample protocol).

    Samples are ordered by key first, so the assignment does not depend on bag order.
    """
    keys = [sample_key(dataset, i) for i in range(len(dataset))]
    if len(set(keys)) != len(keys):
        raise DatasetError(f"{dataset.modality}: two samples share an episode and an index")
    order = np.argsort(keys, kind="stable")
    labels = np.array(dataset.materials)[order]
    smallest = min(np.unique(labels, return_counts=True)[1], default=0)
    if smallest < n_splits:
        raise DatasetError(
            f"{dataset.modality}: a material has {smallest} samples, fewer than {n_splits} folds"
        )
    splitter = StratifiedKFold(n_splits=n_splits, shuffle=True, random_state=seed)
    folds = [
        sorted(keys[order[i]] for i in test) for _, test in splitter.split(np.zeros(len(labels)), labels)
    ]
    return folds


def fold_parts(
    dataset: ModalityDataset, protocol: str, folds: Sequence[Sequence[str]], fold: int
) -> FoldParts:
    """Return the rows of ``dataset`` in the train, validation and test parts of ``fold``.

    ``folds`` are object ids (by object) or sample keys (by sample), as the functions above
    return them.
    """
    if protocol not in PROTOCOLS:
        raise DatasetError(f"unknown protocol {protocol!r}; known: {list(PROTOCOLS)}")
    test_fold, val_fold = fold_roles(len(folds), fold)
    member = {name: k for k, fold_members in enumerate(folds) for name in fold_members}
    if protocol == "by_object":
        names = list(dataset.object_ids)
    else:
        names = [sample_key(dataset, i) for i in range(len(dataset))]
    assigned = np.array([member.get(name, -1) for name in names])
    if (assigned < 0).any():
        missing = names[int(np.flatnonzero(assigned < 0)[0])]
        raise DatasetError(f"{dataset.modality}: {missing} is in no fold of the {protocol} split")
    test = np.flatnonzero(assigned == test_fold)
    val = np.flatnonzero(assigned == val_fold) if val_fold is not None else np.zeros(0, np.int64)
    train = np.flatnonzero((assigned != test_fold) & (assigned != (-2 if val_fold is None else val_fold)))
    return FoldParts(train, val, test)
