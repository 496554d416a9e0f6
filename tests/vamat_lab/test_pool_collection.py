"""Collection at scale: chunks, shards, merged bags, and sharded collection on a Dask cluster."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from vamat_bag.merge import BagMergeError, merge_bags
from vamat_bag.writer import BagWriter
from vamat_classify.dataset_cache import read_bag
from vamat_lab import pools
from vamat_lab.shards import Shard, chunk_objects
from vamat_lab.study.collection import StudyCollection, planned_bags

REPO = Path(__file__).resolve().parents[2]
STORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.mark.parametrize(
    ("text", "shard"), [("0/1", Shard(0, 1)), ("3/4", Shard(3, 4)), (" 1 / 2 ", Shard(1, 2))]
)
def test_shards_parse_as_k_of_n(text: str, shard: Shard) -> None:
    assert Shard.parse(text) == shard


@pytest.mark.parametrize("text", ["4/4", "1", "-1/2", "a/b", "0/0"])
def test_bad_shards_are_refused(text: str) -> None:
    with pytest.raises(ValueError, match="K/N"):
        Shard.parse(text)


def test_shards_deal_every_chunk_exactly_once() -> None:
    for count in (1, 2, 3, 7):
        owners = [[k for k in range(count) if Shard(k, count).takes(j)] for j in range(20)]
        assert all(len(owner) == 1 for owner in owners)


def test_chunks_keep_the_order_and_cover_every_object() -> None:
    objects = [f"o{i}" for i in range(7)]
    assert chunk_objects(objects, 3) == [("o0", "o1", "o2"), ("o3", "o4", "o5"), ("o6",)]
    assert chunk_objects(objects, 0) == [tuple(objects)]
    assert chunk_objects([], 5) == []


def test_priors_keep_their_folders_under_the_models_root(tmp_path: Path) -> None:
    """A prior is ``<models>/priors/<pool>-<key>/``, keyed as before, so existing priors are found."""
    folder = pools.prior_folder(Path("models"), Path("bags/pool1k-0123456789ab"), {"epochs": 2, "seed": 0})
    assert folder == Path("models/priors/pool1k-c30f90190db6")
    assert pools.default_prior(tmp_path) is None  # nothing pretrained under this models root


def test_chunk_bags_do_not_depend_on_the_shard_count() -> None:
    materials = {f"study63_{i:03d}": "wood" for i in range(5)}
    collection = StudyCollection("pool", "study63", tuple(sorted(materials)), chunk_size=2)
    planned = planned_bags(collection, materials)
    assert [p.objects for p in planned] == [
        ("study63_000", "study63_001"),
        ("study63_002", "study63_003"),
        ("study63_004",),
    ]
    assert [p.run_id.rsplit("-", 1)[1] for p in planned] == ["c0", "c1", "c2"]
    assert all(p.seed == 0 for p in planned)
    unchunked = planned_bags(StudyCollection("pool", "study63", tuple(sorted(materials))), materials)
    assert unchunked[0].run_id.endswith("-e0") and len(unchunked) == 1


def write_bag(path: Path, texts: list[str], start_ns: int) -> None:
    with BagWriter(path) as writer:
        channel = writer.add_topic("/chatter", "std_msgs/msg/String")
        for i, text in enumerate(texts):
            data = bytes(STORE.serialize_cdr(STORE.types["std_msgs/msg/String"](text), "std_msgs/msg/String"))
            writer.write(channel, data, start_ns + i, start_ns + i)


def test_merged_bags_read_as_one_bag_and_link_their_files(tmp_path: Path) -> None:
    write_bag(tmp_path / "a", ["a0", "a1"], 1_000)
    write_bag(tmp_path / "b", ["b0"], 5_000)
    merged = merge_bags([tmp_path / "a", tmp_path / "b"], tmp_path / "ab")
    with Reader(merged) as reader:
        texts = [STORE.deserialize_cdr(raw, c.msgtype).data for c, _, raw in reader.messages()]
        assert reader.message_count == 3
    assert sorted(texts) == ["a0", "a1", "b0"]
    info = yaml.safe_load((merged / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["topics_with_message_count"][0]["message_count"] == 3
    assert len(info["files"]) == 2 and info["duration"]["nanoseconds"] == 4_000
    files = sorted(merged.glob("*.mcap"))
    assert files[0].stat().st_ino == (tmp_path / "a" / "a_0.mcap").stat().st_ino  # a link, not a copy
    assert merge_bags([tmp_path / "a", tmp_path / "b"], tmp_path / "ab") == merged  # done: kept as it is
    with pytest.raises(BagMergeError, match="not the merge"):
        merge_bags([tmp_path / "a"], tmp_path / "ab")
    (tmp_path / "c").mkdir()
    with pytest.raises(BagMergeError, match="no metadata.yaml"):
        merge_bags([tmp_path / "a", tmp_path / "c"], tmp_path / "ac")


def sample_digests(bag: Path) -> dict[tuple[str, str, int], str]:
    """Return a content hash of every sample of a bag, keyed by (episode, modality, index)."""
    digests = {}
    for modality, data in read_bag(bag).items():
        for i, array in enumerate(data.inputs):
            key = (data.episode_ids[i], modality, data.indices[i])
            digests[key] = hashlib.sha256(array.tobytes()).hexdigest()
    return digests


@pytest.mark.graph
def test_two_shards_on_dask_give_the_samples_of_one_unsharded_run(tmp_path: Path, cell_config_under) -> None:
    manifest = tmp_path / "twopool.yaml"
    manifest.write_text("seed: 7\ngenerated: {prefix: twopool, size: 2, shares_of: study63}\n")
    config = cell_config_under(tmp_path)

    def collect(*extra: str) -> str:
        result = subprocess.run(
            [
                sys.executable,
                str(REPO / "scripts" / "collect.py"),
                "--object-set",
                str(manifest),
                "--config",
                str(config),
                *extra,
            ],
            capture_output=True,
            text=True,
            timeout=280,
            check=False,
        )
        assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
        return result.stdout

    sharded = collect("--chunk-size", "1", "--engine", "dask", "--workers", "2")
    assert "2 shard task(s)" in sharded
    merged = Path(sharded.rsplit("merged: ", 1)[1].strip())
    unsharded = collect("--chunk-size", "2", "--merge")
    whole = Path(unsharded.rsplit("merged: ", 1)[1].strip())
    assert merged != whole and len(list(merged.glob("*.mcap"))) == 2
    digests = sample_digests(merged)
    assert len(digests) == 2 * (4 + 6) * 3  # 2 objects x (attention 4 + random 6) x 3 modalities
    assert digests == sample_digests(whole)
    again = collect("--chunk-size", "1", "--shard", "1/2")  # resumed: the chunk is there
    assert "1 bag(s) of shard 1/2" in again
