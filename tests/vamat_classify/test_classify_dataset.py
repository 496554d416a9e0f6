"""Datasets from bags: labels through episodes, the npz cache, and splits by object."""

from pathlib import Path

import numpy as np
import pytest
from classify_synth import MATERIALS, write_synthetic_bag

from vamat_bag.cell_topics import topic_role
from vamat_bag.reader import BagReader
from vamat_classify.core.dataset import (
    DatasetError,
    ModalityDataset,
    object_materials,
    split_by_object,
    stratified_group_folds,
)
from vamat_classify.dataset_cache import cache_entry, load_bags, read_bag


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    path = tmp_path_factory.mktemp("bags") / "synthetic"
    return path, write_synthetic_bag(path, objects_per_material=2, samples_per_modality=2,
                                     strategies=("random", "attention"))


def test_every_sample_is_labelled_through_its_episode(bag: tuple[Path, dict[str, str]]) -> None:
    path, truth = bag
    datasets = read_bag(path)
    for modality, dataset in datasets.items():
        assert len(dataset) == len(truth) * 2 * 2, modality
        assert all(truth[o] == m for o, m in zip(dataset.object_ids, dataset.materials, strict=True))
        assert set(dataset.strategies) == {"random", "attention"}
    assert datasets["vision"].inputs[0].dtype == np.uint8 and datasets["vision"].inputs[0].shape[2] == 3
    assert datasets["audio"].inputs[0].ndim == 1 and datasets["audio"].sample_rates_hz[0] == 16000


def test_cache_round_trips_without_pickle(bag: tuple[Path, dict[str, str]], tmp_path: Path) -> None:
    path, _ = bag
    first = load_bags([path], tmp_path)
    entry = cache_entry(tmp_path, path)
    assert (entry / "complete").is_file() and (entry / "vision.npz").is_file()
    with np.load(entry / "audio.npz", allow_pickle=False) as arrays:
        assert len(arrays.files) == len(first["audio"])
    second = load_bags([path], tmp_path)
    for modality in first:
        assert second[modality].object_ids == first[modality].object_ids
        assert all(np.array_equal(a, b) for a, b in
                   zip(first[modality].inputs, second[modality].inputs, strict=True))


def test_select_filters_strategy_and_objects(bag: tuple[Path, dict[str, str]]) -> None:
    vision = read_bag(bag[0])["vision"]
    some = sorted(set(vision.object_ids))[:3]
    chosen = vision.select(strategy="attention", objects=some)
    assert set(chosen.strategies) == {"attention"} and set(chosen.object_ids) == set(some)
    assert not set(vision.select(exclude_objects=some).object_ids) & set(some)


@pytest.mark.parametrize("seed", [0, 1, 7])
@pytest.mark.parametrize("n_splits", [3, 5])
def test_splits_never_share_an_object(seed: int, n_splits: int) -> None:
    rng = np.random.default_rng(seed)
    objects = {f"o{i}": MATERIALS[int(rng.integers(len(MATERIALS)))] for i in range(40)}
    for fold in range(n_splits):
        split = split_by_object(objects, n_splits=n_splits, fold=fold, seed=seed)
        parts = [set(split.train_objects), set(split.val_objects), set(split.test_objects)]
        assert sum(len(p) for p in parts) == len(objects) == len(set.union(*parts))
        assert not (parts[0] & parts[1] or parts[0] & parts[2] or parts[1] & parts[2])
    assert split_by_object(objects, n_splits=n_splits, seed=seed) == split_by_object(
        objects, n_splits=n_splits, seed=seed)


def test_folds_are_stratified_and_cover_every_object() -> None:
    study = {f"{m}_{k}": m for m, count in zip(MATERIALS, (14, 6, 13, 10, 10, 10), strict=True)
             for k in range(count)}
    folds = stratified_group_folds(study, 5, seed=3)
    assert sorted(o for f in folds for o in f) == sorted(study)
    for material in MATERIALS:
        per_fold = [sum(study[o] == material for o in f) for f in folds]
        assert max(per_fold) - min(per_fold) <= 1, (material, per_fold)


def test_sample_split_of_no_objects_is_refused() -> None:
    with pytest.raises(DatasetError):
        split_by_object({"a": "wood"}, n_splits=3)


def test_an_object_with_two_materials_is_refused() -> None:
    one, two = ModalityDataset("vision"), ModalityDataset("touch")
    image = np.zeros((4, 4, 3), np.uint8)
    one.append(image, material="wood", object_id="x", episode_id="e", strategy="random", index=0)
    two.append(image, material="iron", object_id="x", episode_id="e", strategy="random", index=0)
    with pytest.raises(DatasetError, match="labelled"):
        object_materials([one, two])


def test_a_bag_is_read_with_its_own_schemas_and_namespace(tmp_path: Path) -> None:
    from ament_index_python.packages import get_package_share_directory
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    share = Path(get_package_share_directory("vamat_msgs")) / "msg"
    store = get_typestore(Stores.ROS2_JAZZY)
    grown = (share / "EpisodeEvent.msg").read_text() + "\nfloat64 future_field\n"
    store.register(get_types_from_msg(grown, "vamat_msgs/msg/EpisodeEvent"))
    time = store.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
    header = store.types["std_msgs/msg/Header"](stamp=time, frame_id="")
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        episode = writer.add_connection("/cell7/cell/episode", "vamat_msgs/msg/EpisodeEvent", typestore=store)
        event = store.types["vamat_msgs/msg/EpisodeEvent"](
            header=header, episode_id="e", object_id="o", strategy="random", event=0, n_vision=0, n_touch=0,
            n_audio=0, message="", stop_reason="", cost_s=0.0, future_field=1.5)
        writer.write(episode, 1, store.serialize_cdr(event, event.__msgtype__))
    assert all(len(d) == 0 for d in read_bag(tmp_path / "bag").values())  # no samples, no failure
    with BagReader(tmp_path / "bag") as reader:
        (message,) = reader.messages()
        assert topic_role(message.topic) == "episode"
        assert message.message.future_field == 1.5  # decoded with the bag's own schema
