"""Bags from strangers: a type a bag names is data, checked before anything is decoded or imported.

Each crafted bag is a tiny real run bag with one channel's schema changed: a sample type renamed
to an installed non-interface module (``this``, whose import prints the Zen of Python), a
foreign type on a cell topic, the cell's name over another definition, a missing package, a
malformed name. Each is refused in one line that names the topic and the type; the replay's
command line and the bag player exit 2 before any cell starts, and ``this`` is never imported.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from test_playback import EPISODES, write_run_bag

from vamat_bag.cell_topics import ForeignChannelError
from vamat_bag.dataset import labelled_samples
from vamat_bag.message_definitions import (
    MessageDefinitionError,
    MessageDefinitionSource,
    check_recorded_type,
    resolve_message_class,
)
from vamat_bag.playback import PlaybackError, check_replayable

REPO = Path(__file__).resolve().parents[2]
TOPIC = "/cell/samples/vision"
SAMPLE = MessageDefinitionSource().get("vamat_msgs/msg/Sample").text
STRING = MessageDefinitionSource().get("std_msgs/msg/String").text
#: name of the crafted bag -> (the type its vision samples are said to be, the definition stored).
CRAFTED = {
    "zen": ("this/msg/Sample", SAMPLE),
    "foreign": ("std_msgs/msg/String", STRING),
    "other_definition": ("vamat_msgs/msg/Sample", "string episode_id\nstring modality\n"),
    "missing_package": ("nosuch_msgs/msg/Sample", SAMPLE),
    "malformed": ("Vamat-msgs/msg/sample", SAMPLE),
}
#: What the one line says about each: a cell topic must carry the cell's type first of all.
REASONS = {
    "zen": "not the cell's vamat_msgs/msg/Sample",
    "foreign": "not the cell's vamat_msgs/msg/Sample",
    "other_definition": "the bag's definition is not the installed one",
    "missing_package": "not the cell's vamat_msgs/msg/Sample",
    "malformed": "not the cell's vamat_msgs/msg/Sample",
}
#: What the check of a type name alone says, wherever the type is recorded.
NAME_REASONS = {
    "this/msg/Sample": "is not in the ament index",
    "nosuch_msgs/msg/Sample": "is not in the ament index",
    "Vamat-msgs/msg/sample": "not a well-formed ROS 2 interface name",
    "vamat_msgs/msg/sample": "not a well-formed ROS 2 interface name",
    "vamat__msgs/msg/Sample": "not a well-formed ROS 2 interface name",
    "vamat_cell/msg/Sample": "is not an installed interface",
}
ZEN = "Beautiful is better than ugly"


def craft(source: Path, target: Path, type_name: str, text: str) -> Path:
    """Copy the bag's messages into ``target``, the schema of ``TOPIC`` replaced."""
    target.mkdir(parents=True)
    with (target / "crafted_0.mcap").open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="vamat-tests")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for mcap in sorted(source.glob("*.mcap")):
            with mcap.open("rb") as recorded:
                for schema, channel, message in make_reader(recorded).iter_messages(log_time_order=True):
                    crafted = channel.topic == TOPIC
                    name, data = (type_name, text.encode()) if crafted else (schema.name, schema.data)
                    if name not in schemas:
                        schemas[name] = writer.register_schema(name, "ros2msg", data)
                    if channel.topic not in channels:
                        channels[channel.topic] = writer.register_channel(
                            channel.topic, channel.message_encoding, schemas[name], channel.metadata)
                    writer.add_message(channels[channel.topic], message.log_time, message.data,
                                       message.publish_time)
        writer.finish()
    return target


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_run_bag(tmp_path_factory.mktemp("run") / "run", EPISODES).path


@pytest.fixture(scope="module")
def crafted(run_bag: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("crafted")
    return {case: craft(run_bag, root / case, *schema) for case, schema in CRAFTED.items()}


def test_the_uncrafted_bag_replays(run_bag: Path) -> None:
    assert check_replayable(run_bag) > 0


@pytest.mark.parametrize("case", CRAFTED)
def test_a_crafted_channel_is_refused_in_one_line_before_anything_is_decoded(crafted, case: str) -> None:
    with pytest.raises(PlaybackError) as refused:
        check_replayable(crafted[case])
    message = str(refused.value)
    assert "\n" not in message and TOPIC in message and CRAFTED[case][0] in message, message
    assert REASONS[case] in message, message
    with pytest.raises(ForeignChannelError, match=REASONS[case]):
        labelled_samples(crafted[case])  # training refuses it as well
    assert "this" not in sys.modules


@pytest.mark.parametrize("type_name", NAME_REASONS)
def test_a_type_name_must_be_well_formed_and_installed(type_name: str) -> None:
    with pytest.raises(MessageDefinitionError, match=NAME_REASONS[type_name]):
        check_recorded_type(type_name, SAMPLE, MessageDefinitionSource())


def test_the_installed_definition_passes_whatever_its_comments() -> None:
    commented = "# a sample\n" + SAMPLE.replace("\n", "  # noted\n", 3)
    check_recorded_type("vamat_msgs/msg/Sample", commented, MessageDefinitionSource())


def test_no_module_is_imported_for_a_name_that_is_no_installed_interface() -> None:
    for name in ("this/msg/Sample", "os/msg/Path", "vamat_cell/msg/Sample", "vamat_msgs/msg/NoSuch"):
        with pytest.raises(MessageDefinitionError):
            resolve_message_class(name)
    assert "this" not in sys.modules
    assert resolve_message_class("vamat_msgs/msg/Sample").__name__ == "Sample"


def run_python(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "ROS_DOMAIN_ID": "201", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=120, check=False)


@pytest.mark.graph
def test_the_replay_and_the_bag_player_refuse_the_zen_bag_with_exit_2(crafted, tmp_path: Path) -> None:
    replay = run_python([str(REPO / "scripts" / "run_cell.py"), "--replay", str(crafted["zen"])], tmp_path)
    errors = [line for line in replay.stderr.splitlines() if "error" in line]
    assert replay.returncode == 2 and len(errors) == 1, replay.stderr
    assert "this/msg/Sample" in errors[0] and TOPIC in errors[0]
    assert ZEN not in replay.stdout + replay.stderr and not (tmp_path / "runs").exists()

    player = run_python(["-m", "vamat_cell.bag_player_node", "--ros-args", "-p", f"bag:={crafted['zen']}"],
                        tmp_path)
    output = player.stdout + player.stderr
    assert player.returncode == 2 and "cannot replay" in output and "this/msg/Sample" in output, output
    assert ZEN not in output and "Traceback" not in output


def test_training_refuses_a_foreign_bag_in_one_line_with_exit_2(crafted, tmp_path: Path) -> None:
    train = run_python([str(REPO / "scripts" / "train.py"), "--bag", str(crafted["foreign"]),
                        "--output-dir", str(tmp_path / "models")], tmp_path)
    assert train.returncode == 2, train.stderr
    assert train.stderr.strip().splitlines()[-1] == (
        f"train.py: error: {TOPIC} carries 'std_msgs/msg/String', not the cell's vamat_msgs/msg/Sample")
    assert "Traceback" not in train.stderr and not (tmp_path / "models").exists()
