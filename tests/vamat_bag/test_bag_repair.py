"""Repairing a killed recorder's bag, and a respawned recorder going on in the next file.

The crashed bags are written by a process that SIGKILLs itself, as a crash leaves them: no
summary, no footer, no ``metadata.yaml``, the file lock released by the kernel.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from vamat_bag.metadata import QosProfile
from vamat_bag.reader import BagReader
from vamat_bag.repair import BagRepairError, repair_bag, unfinished_bags
from vamat_bag.writer import BagExistsError, BagWriter, BagWriterConfig
from vamat_cell.launcher import repair_unfinished_bags

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"

STORE = get_typestore(Stores.ROS2_JAZZY)
STRING = "std_msgs/msg/String"

CRASH = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    from rosbags.typesys import Stores, get_typestore
    from vamat_bag.writer import BagWriter, BagWriterConfig
    store = get_typestore(Stores.ROS2_JAZZY)
    bag, first, kept = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    writer = BagWriter(bag, BagWriterConfig(chunk_size=1 << 20, flush_interval_s=3600), resume=True)
    channel = writer.add_topic("/chatter", "std_msgs/msg/String")
    for index in range(first, first + kept + 1):
        if index == first + kept:
            writer.flush()  # the last message is never flushed: the crash loses it
        text = store.types["std_msgs/msg/String"](f"message {index}")
        writer.write(channel, bytes(store.serialize_cdr(text, "std_msgs/msg/String")), 1000 + index)
    os.kill(os.getpid(), signal.SIGKILL)
""")


def crash_while_recording(bag: Path, first: int, kept: int) -> None:
    """Record ``kept`` flushed messages numbered from ``first`` into ``bag``, then die of SIGKILL."""
    done = subprocess.run([sys.executable, "-c", CRASH, str(bag), str(first), str(kept)], check=False)
    assert done.returncode == -signal.SIGKILL


def texts_by_rosbags(bag: Path) -> list[str]:
    with Reader(bag) as reader:
        return [STORE.deserialize_cdr(data, connection.msgtype).data
                for connection, _, data in reader.messages()]


def texts_by_mcap(bag: Path) -> list[str]:
    texts = []
    for path in sorted(bag.glob("*.mcap")):
        with path.open("rb") as stream:
            texts += [STORE.deserialize_cdr(message.data, schema.name).data
                      for schema, _, message in make_reader(stream).iter_messages()]
    return texts


def test_a_killed_recorders_bag_is_repaired_for_rosbags_and_mcap(tmp_path: Path) -> None:
    bag = tmp_path / "killed"
    crash_while_recording(bag, first=0, kept=40)
    assert unfinished_bags(tmp_path) == [bag]
    with pytest.raises(Exception):  # noqa: B017 - rosbags refuses it for lack of metadata.yaml
        texts_by_rosbags(bag)
    report = repair_bag(bag)
    expected = [f"message {index}" for index in range(40)]
    assert report.repaired == ("killed_0.mcap",) and report.messages == 40
    assert texts_by_rosbags(bag) == expected and texts_by_mcap(bag) == expected
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 40 and info["custom_data"] == {"repaired": "true"}
    assert info["topics_with_message_count"][0]["topic_metadata"]["type"] == STRING
    assert unfinished_bags(tmp_path) == []
    assert repair_bag(bag).repaired == (), "a finished bag is left as it is"


def test_a_respawned_recorder_goes_on_in_the_next_file_of_the_same_bag(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    crash_while_recording(bag, first=0, kept=10)
    crash_while_recording(bag, first=100, kept=5)  # it crashed again after its respawn
    with BagWriter(bag, resume=True) as writer:
        channel = writer.add_topic("/chatter", STRING)
        text = STORE.types[STRING]("the last")
        writer.write(channel, bytes(STORE.serialize_cdr(text, STRING)), 5000)
    assert sorted(path.name for path in bag.glob("*.mcap")) == ["run_0.mcap", "run_1.mcap", "run_2.mcap"]
    expected = [f"message {i}" for i in range(10)] + [f"message {i}" for i in range(100, 105)] + ["the last"]
    assert texts_by_rosbags(bag) == expected
    with BagReader(bag) as reader:
        assert reader.complete and [m.message.data for m in reader.messages()] == expected
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == ["run_0.mcap", "run_1.mcap", "run_2.mcap"]
    assert [entry["message_count"] for entry in info["files"]] == [10, 5, 1]
    assert info["message_count"] == 16


def test_a_split_bag_counts_the_same_in_its_metadata_mcap_and_rosbags(tmp_path: Path) -> None:
    """The respawned recorder sees /rosout offered by other publishers than the first one did."""
    bag = tmp_path / "split"
    one = QosProfile(history="keep_last", depth=1000, reliability="reliable", durability="transient_local")
    two = QosProfile(history="keep_last", depth=10, reliability="best_effort", durability="volatile")
    log = STORE.types[STRING]("a log line")
    for number, (offers, count) in enumerate((([one], 7), ([one, two], 5))):
        writer = BagWriter(bag, resume=number > 0)
        rosout, chatter = writer.add_topic("/rosout", STRING, offers), writer.add_topic("/chatter", STRING)
        for index in range(count):
            writer.write(rosout, bytes(STORE.serialize_cdr(log, STRING)), 1000 * number + 2 * index)
            writer.write(chatter, bytes(STORE.serialize_cdr(log, STRING)), 1000 * number + 2 * index + 1)
        if number == 0:
            writer.flush()
            writer._stream.close()  # noqa: SLF001 (the first recorder dies without closing its file)
        else:
            writer.close()
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    by_metadata = {}
    for entry in info["topics_with_message_count"]:
        name = entry["topic_metadata"]["name"]
        by_metadata[name] = by_metadata.get(name, 0) + entry["message_count"]
    with Reader(bag) as reader:
        by_rosbags = {name: topic.msgcount for name, topic in reader.topics.items()}
        read_by_rosbags = sum(1 for _ in reader.messages())
    assert by_metadata == by_rosbags == {"/rosout": 12, "/chatter": 12}
    assert info["message_count"] == read_by_rosbags == len(texts_by_mcap(bag)) == 24
    assert [entry["message_count"] for entry in info["files"]] == [14, 10]


def test_a_finished_bag_is_never_continued_and_a_recorded_file_never_repaired(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "done") as writer:
        writer.add_topic("/chatter", STRING)
    with pytest.raises(BagExistsError, match="exists already"):
        BagWriter(tmp_path / "done", resume=True)
    live = BagWriter(tmp_path / "live", BagWriterConfig(flush_interval_s=3600))
    with pytest.raises(BagRepairError, match="is being recorded"):
        repair_bag(tmp_path / "live")
    live.close()


def test_a_bag_cut_inside_a_record_keeps_what_comes_before(tmp_path: Path) -> None:
    bag = tmp_path / "cut"
    with BagWriter(bag, BagWriterConfig(chunk_size=256)) as writer:
        channel = writer.add_topic("/chatter", STRING)
        for index in range(50):
            text = STORE.types[STRING](f"message {index} " + "x" * 40)
            writer.write(channel, bytes(STORE.serialize_cdr(text, STRING)), index)
    (bag / "metadata.yaml").unlink()
    mcap = bag / "cut_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2 + 7])
    report = repair_bag(bag)
    kept = texts_by_rosbags(bag)
    assert 10 < report.messages == len(kept) < 50
    assert kept == [f"message {index} " + "x" * 40 for index in range(len(kept))]


def test_a_cell_start_repairs_the_unfinished_bags_beside_its_own(tmp_path: Path) -> None:
    crash_while_recording(tmp_path / "crashed", first=0, kept=3)
    live = BagWriter(tmp_path / "recording", BagWriterConfig(flush_interval_s=3600))
    repair_unfinished_bags(tmp_path)
    assert texts_by_rosbags(tmp_path / "crashed") == ["message 0", "message 1", "message 2"]
    assert unfinished_bags(tmp_path) == [tmp_path / "recording"], "a bag being recorded is left alone"
    live.close()


def test_the_repair_script_repairs_every_unfinished_bag(tmp_path: Path) -> None:
    crash_while_recording(tmp_path / "a", first=0, kept=2)
    crash_while_recording(tmp_path / "b", first=0, kept=1)
    done = subprocess.run([sys.executable, str(SCRIPTS / "repair_bag.py"), "--all", str(tmp_path)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [f"repaired {tmp_path / 'a'}: reindexed a_0.mcap; 2 messages readable",
                                        f"repaired {tmp_path / 'b'}: reindexed b_0.mcap; 1 messages readable"]
    refused = subprocess.run([sys.executable, str(SCRIPTS / "repair_bag.py"), str(tmp_path / "none")],
                             capture_output=True, text=True, check=False)
    assert refused.returncode == 2 and "cannot repair" in refused.stderr


def test_a_continued_bag_knows_the_latched_messages_it_holds(tmp_path: Path) -> None:
    """Latched publishers hand their history to a respawned recorder: it must not be recorded twice."""
    latched = QosProfile(history="keep_last", depth=50, durability="transient_local")
    data = bytes(STORE.serialize_cdr(STORE.types[STRING]("kept"), STRING))
    with BagWriter(tmp_path / "run") as writer:
        writer.write(writer.add_topic("/cell/episode", STRING, [latched]), data, 10, publish_time_ns=7)
        writer.write(writer.add_topic("/chatter", STRING), data, 11, publish_time_ns=8)
    (tmp_path / "run" / "metadata.yaml").unlink()  # its recorder died before writing it
    resumed = BagWriter(tmp_path / "run", resume=True)
    assert resumed.recorded_before("/cell/episode", 7)
    assert not resumed.recorded_before("/cell/episode", 8) and not resumed.recorded_before("/chatter", 8)
    resumed.close()
