"""The study's protocols: by-object folds share no object, by-sample folds stratify the samples."""

from __future__ import annotations

import numpy as np
import pytest
from classify_synth import MATERIALS

from vamat_classify.core.dataset import DatasetError, ModalityDataset
from vamat_classify.core.protocols import fold_parts, fold_roles, object_folds, sample_folds, sample_key


def dataset(objects_per_material: int = 4, samples: int = 5) -> ModalityDataset:
    data = ModalityDataset("vision")
    for material in MATERIALS:
        for k in range(objects_per_material):
            for index in range(samples):
                data.append(
                    np.zeros((2, 2, 3), np.uint8),
                    material=material,
                    object_id=f"{material}{k}",
                    episode_id=f"{material}{k}:random",
                    strategy="random",
                    index=index,
                )
    return data


@pytest.mark.parametrize("n_splits", [2, 3, 5])
def test_by_object_parts_never_share_an_object(n_splits: int) -> None:
    data = dataset(objects_per_material=5)
    folds = object_folds(dict(zip(data.object_ids, data.materials, strict=True)), n_splits, seed=3)
    tested = []
    for fold in range(n_splits):
        parts = fold_parts(data, "by_object", folds, fold)
        objects = [{data.object_ids[i] for i in rows} for rows in (parts.train, parts.val, parts.test)]
        assert not (objects[0] & objects[1] or objects[0] & objects[2] or objects[1] & objects[2])
        assert len(parts.train) + len(parts.val) + len(parts.test) == len(data)
        assert {data.materials[i] for i in parts.test} == set(MATERIALS)  # stratified
        assert (len(parts.val) == 0) == (n_splits == 2)
        tested += list(parts.test)
    assert sorted(tested) == list(range(len(data)))  # every sample is tested exactly once


def test_by_sample_folds_are_stratified_and_share_objects() -> None:
    data = dataset()
    folds = sample_folds(data, 5, seed=0)
    assert sorted(k for fold in folds for k in fold) == sorted(sample_key(data, i) for i in range(len(data)))
    parts = fold_parts(data, "by_sample", folds, 0)
    shared = {data.object_ids[i] for i in parts.test} & {data.object_ids[i] for i in parts.train}
    assert shared  # what makes this protocol measure seen objects
    counts = np.unique([data.materials[i] for i in parts.test], return_counts=True)[1]
    assert counts.max() - counts.min() <= 1


def test_by_sample_folds_do_not_depend_on_sample_order() -> None:
    data = dataset()
    reordered = data.subset(np.random.default_rng(0).permutation(len(data)))
    assert sample_folds(data, 3, seed=1) == sample_folds(reordered, 3, seed=1)


def test_validation_is_the_next_fold() -> None:
    assert fold_roles(5, 4) == (4, 0)
    assert fold_roles(2, 1) == (1, None)
    with pytest.raises(DatasetError):
        fold_roles(3, 3)


def test_too_few_samples_or_unknown_samples_are_refused() -> None:
    with pytest.raises(DatasetError, match="fewer than"):
        sample_folds(dataset(objects_per_material=1, samples=2), 3, seed=0)
    data = dataset()
    with pytest.raises(DatasetError, match="in no fold"):
        fold_parts(data, "by_object", [["nothing"], ["else"]], 0)
    with pytest.raises(DatasetError, match="unknown protocol"):
        fold_parts(data, "by_magic", [[], []], 0)
