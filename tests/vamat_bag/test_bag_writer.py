"""The MCAP bag writer and reader: rosbag2's schema and metadata formats, read back by rosbags and mcap."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from vamat_bag.message_definitions import (
    SEPARATOR,
    InterfaceType,
    MessageDefinitionError,
    MessageDefinitionSource,
    package_share,
    parse_dependencies,
)
from vamat_bag.metadata import QosProfile, qos_profiles_yaml
from vamat_bag.reader import BagReader, schema_types
from vamat_bag.writer import COMPRESSIONS, BagExistsError, BagWriter, BagWriterConfig, mcap_path

EVENT = "std_srvs/srv/SetBool_Event"
STORE = get_typestore(Stores.ROS2_JAZZY)
DEFINITIONS = MessageDefinitionSource()


def share_text(package: str, relative: str) -> str:
    return (package_share(package) / relative).read_text()


def event_typestore():
    """A typestore that knows SetBool_Event, built from the bag schema the writer stores."""
    definition = DEFINITIONS.get(EVENT)
    store = get_typestore(Stores.EMPTY)
    store.register(schema_types(Schema(id=1, name=EVENT, encoding=definition.encoding, data=definition.data)))
    return store


def image(rng: np.random.Generator, stamp_s: int) -> object:
    types = STORE.types
    pixels = rng.integers(0, 256, size=(4, 6, 3), dtype=np.uint8)
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=stamp_s, nanosec=5),
                                          frame_id="camera_color_optical_frame")
    return types["sensor_msgs/msg/Image"](header=header, height=4, width=6, encoding="rgb8", is_bigendian=0,
                                          step=18, data=pixels.reshape(-1))


def set_bool_event(store, request: bool | None, response: tuple[bool, str] | None, event_type: int) -> object:
    types = store.types
    info = types["service_msgs/msg/ServiceEventInfo"](
        event_type=event_type, stamp=types["builtin_interfaces/msg/Time"](sec=7, nanosec=9),
        client_gid=np.arange(16, dtype=np.uint8), sequence_number=3)
    requests = [] if request is None else [types["std_srvs/srv/SetBool_Request"](data=request)]
    responses = [] if response is None else [types["std_srvs/srv/SetBool_Response"](*response)]
    return types[EVENT](info=info, request=requests, response=responses)


@pytest.fixture(params=sorted(COMPRESSIONS))
def recorded(request: pytest.FixtureRequest,
             tmp_path: Path) -> tuple[Path, list[tuple[str, str, object, int, int]]]:
    """A closed bag of strings, images and service events (each chunk compression), with what was written."""
    rng = np.random.default_rng(0)
    events = event_typestore()
    written = []
    qos = [QosProfile(history="keep_last", depth=10, durability="transient_local")]
    config = BagWriterConfig(chunk_size=4096, compression=request.param)
    with BagWriter(tmp_path / "run", config, custom_data={"run_id": "run"}) as writer:
        chatter = writer.add_topic("/chatter", "std_msgs/msg/String", qos)
        camera = writer.add_topic("/camera/color/image_raw", "sensor_msgs/msg/Image")
        service = writer.add_topic("/switch/_service_event", EVENT)
        for index in range(6):
            log_ns, publish_ns = 1_000_000 + 10 * index, 999_000 + 10 * index
            text = STORE.types["std_msgs/msg/String"](f"hello {index}")
            streams = [(chatter, "/chatter", "std_msgs/msg/String", text, STORE),
                       (camera, "/camera/color/image_raw", "sensor_msgs/msg/Image", image(rng, index), STORE)]
            if index < 2:
                event = set_bool_event(events, True, None, 1) if index == 0 else \
                    set_bool_event(events, None, (True, "switched"), 2)
                streams.append((service, "/switch/_service_event", EVENT, event, events))
            for channel, topic, type_name, message, store in streams:
                data = bytes(store.serialize_cdr(message, type_name))
                writer.write(channel, data, log_ns, publish_ns)
                written.append((topic, type_name, message, log_ns, publish_ns, data))
    return tmp_path / "run", written


def assert_same(actual: object, expected: object) -> None:
    """Compare a decoded message (rosbags or mcap-ros2 object) field by field with what was written."""
    if hasattr(expected, "__dataclass_fields__"):
        for name in expected.__dataclass_fields__:
            if name != "__msgtype__":
                assert_same(getattr(actual, name), getattr(expected, name))
    elif isinstance(expected, np.ndarray):
        np.testing.assert_array_equal(np.asarray(bytearray(actual) if isinstance(actual, bytes) else actual),
                                      expected)
    elif isinstance(expected, list):
        assert len(actual) == len(expected)
        for item, want in zip(actual, expected, strict=True):
            assert_same(item, want)
    else:
        assert actual == expected


def test_schema_is_the_msg_text_then_each_dependency_once_as_rosbag2_writes_it() -> None:
    expected = (share_text("sensor_msgs", "msg/Image.msg")
                + f"\n{SEPARATOR}\nMSG: std_msgs/Header\n" + share_text("std_msgs", "msg/Header.msg")
                + f"\n{SEPARATOR}\nMSG: builtin_interfaces/Time\n"
                + share_text("builtin_interfaces", "msg/Time.msg"))
    definition = DEFINITIONS.get("sensor_msgs/msg/Image")
    assert definition.text == expected
    assert definition.encoding == "ros2msg"
    assert len(SEPARATOR) == 80


def test_custom_message_definition_resolves_same_package_types() -> None:
    text = DEFINITIONS.get("vamat_msgs/msg/Sample").text
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert "MSG: vamat_msgs/AudioClip" in headers
    assert len(headers) == len(set(headers)), "every dependency is written once"
    assert text.startswith(share_text("vamat_msgs", "msg/Sample.msg"))


def test_service_event_definition_is_a_message_with_request_and_response_dependencies() -> None:
    text = DEFINITIONS.get(EVENT).text
    request, response = share_text("std_srvs", "srv/SetBool.srv").split("---\n")
    assert text.startswith("service_msgs/ServiceEventInfo info\nstd_srvs/SetBool_Request[<=1] request\n"
                           "std_srvs/SetBool_Response[<=1] response\n")
    assert f"\n{SEPARATOR}\nMSG: std_srvs/SetBool_Request\n{request}" in text
    assert f"\n{SEPARATOR}\nMSG: std_srvs/SetBool_Response\n{response}" in text
    info = share_text("service_msgs", "msg/ServiceEventInfo.msg")
    assert f"MSG: service_msgs/ServiceEventInfo\n{info}" in text


@pytest.mark.parametrize(("text", "package", "expected"), [
    ("std_msgs/Header header\nPoint[] points # c\n", "geometry_msgs",
     ["geometry_msgs/Point", "std_msgs/Header"]),
    ("# only a comment\n\nuint8 A=1\nstring<=5 name\nfloat64[3] xyz\n", "pkg", []),
    ("AudioClip audio\nAudioClip[<=2] more\n", "vamat_msgs", ["vamat_msgs/AudioClip"]),
])
def test_parse_dependencies(text: str, package: str, expected: list[str]) -> None:
    assert parse_dependencies(text, package) == expected


@pytest.mark.parametrize("name", ["std_msgs/String", "std_srvs/srv/SetBool", "std_msgs/action/X", "/msg/T",
                                  "no_such_pkg/msg/Foo", "std_msgs/msg/NoSuchType"])
def test_bad_or_unknown_type_names_are_refused(name: str) -> None:
    with pytest.raises(MessageDefinitionError):
        MessageDefinitionSource().get(name)


@pytest.mark.parametrize("type_name", ["std_msgs/msg/String", "sensor_msgs/msg/Image",
                                       "vamat_msgs/msg/Sample", "std_srvs/srv/SetBool_Request", EVENT])
def test_type_hash_is_the_installed_rihs01(type_name: str) -> None:
    interface = InterfaceType.parse(type_name)
    stem = interface.name if interface.kind == "msg" else interface.service_name
    hashes = json.loads(share_text(interface.package, f"{interface.kind}/{stem}.json"))["type_hashes"]
    assert DEFINITIONS.get(type_name).type_hash == next(h["hash_string"] for h in hashes
                                                        if h["type_name"] == type_name)


@pytest.mark.parametrize("type_name", ["std_msgs/msg/String", "sensor_msgs/msg/Image",
                                       "vamat_msgs/msg/Sample"])
def test_rosbags_parses_the_schema_into_the_type_that_hashes_to_the_recorded_hash(type_name: str) -> None:
    # (Types with `char` fields, like ServiceEventInfo, are excluded: rosbags hashes `char` wrongly,
    # also in its own built-in Jazzy store.)
    definition = DEFINITIONS.get(type_name)
    store = get_typestore(Stores.EMPTY)
    store.register(schema_types(Schema(id=1, name=type_name, encoding="ros2msg", data=definition.data)))
    assert store.hash_rihs01(type_name) == definition.type_hash


def test_metadata_yaml_describes_the_bag_as_rosbag2_version_9(recorded) -> None:
    bag_dir, written = recorded
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["message_count"] == len(written)
    assert info["relative_file_paths"] == [mcap_path(bag_dir).name]
    log_times = [entry[3] for entry in written]
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(log_times)
    assert info["duration"]["nanoseconds"] == max(log_times) - min(log_times)
    assert info["files"][0]["message_count"] == len(written)
    assert info["custom_data"] == {"run_id": "run"}
    topics = {entry["topic_metadata"]["name"]: entry for entry in info["topics_with_message_count"]}
    assert {name: entry["message_count"] for name, entry in topics.items()} == {
        "/chatter": 6, "/camera/color/image_raw": 6, "/switch/_service_event": 2}
    chatter = topics["/chatter"]["topic_metadata"]
    assert chatter["serialization_format"] == "cdr"
    assert chatter["type_description_hash"] == DEFINITIONS.get("std_msgs/msg/String").type_hash
    assert chatter["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert chatter["offered_qos_profiles"][0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}


def test_mcap_file_has_ros2_profile_schemas_channel_metadata_and_statistics(recorded) -> None:
    bag_dir, written = recorded
    with mcap_path(bag_dir).open("rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    assert summary.statistics.message_count == len(written)
    assert summary.statistics.chunk_count > 1, "small chunks bound what a crash can lose"
    channels = {channel.topic: channel for channel in summary.channels.values()}
    chatter = channels["/chatter"]
    assert chatter.message_encoding == "cdr"
    assert chatter.metadata["topic_type_hash"] == DEFINITIONS.get("std_msgs/msg/String").type_hash
    assert yaml.safe_load(chatter.metadata["offered_qos_profiles"])[0]["history"] == "keep_last"
    assert channels["/camera/color/image_raw"].metadata["offered_qos_profiles"] == ""
    schema = summary.schemas[channels["/switch/_service_event"].schema_id]
    assert (schema.name, schema.encoding) == (EVENT, "ros2msg")


def test_rosbags_reads_back_every_message(recorded) -> None:
    bag_dir, written = recorded
    with Reader(bag_dir) as reader:
        store = get_typestore(Stores.EMPTY)
        for connection in reader.connections:
            store.register(schema_types(Schema(id=connection.id, name=connection.msgtype, encoding="ros2msg",
                                               data=connection.msgdef.data.encode())))
        read = [(connection.topic, connection.msgtype, store.deserialize_cdr(raw, connection.msgtype),
                 timestamp) for connection, timestamp, raw in reader.messages()]
    assert sorted((topic, log_ns) for topic, _, _, log_ns in read) == sorted((w[0], w[3]) for w in written)
    by_key = {(topic, log_ns): message for topic, _, message, log_ns in read}
    for topic, _, message, log_ns, *_ in written:
        assert_same(by_key[(topic, log_ns)], message)


def test_mcap_reader_reads_back_every_message_and_mcap_ros2_decodes_them(recorded) -> None:
    bag_dir, written = recorded
    with mcap_path(bag_dir).open("rb") as stream:
        read = {(channel.topic, message.log_time): message for _, channel, message in
                make_reader(stream).iter_messages()}
        stream.seek(0)
        # mcap-ros2's vendored rosidl parser refuses names with '_' (SetBool_Event), so it
        # decodes the message topics only; the raw bytes of every topic are compared above it.
        decoded = {(channel.topic, message.log_time): value for _, channel, message, value in
                   make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                       topics=["/chatter", "/camera/color/image_raw"])}
    assert len(read) == len(written)
    for topic, type_name, message, log_ns, publish_ns, data in written:
        assert (read[(topic, log_ns)].data, read[(topic, log_ns)].publish_time) == (data, publish_ns)
        if "/srv/" not in type_name:
            assert_same(decoded[(topic, log_ns)], message)


def test_bag_reader_yields_messages_in_log_time_order_with_both_times(recorded) -> None:
    bag_dir, written = recorded
    with BagReader(bag_dir) as reader:
        assert reader.complete
        assert reader.topics["/switch/_service_event"] == EVENT
        read = list(reader.messages())
        only_events = list(reader.messages(topics=["/switch/_service_event"]))
    assert [m.log_time_ns for m in read] == sorted(m.log_time_ns for m in read)
    assert len(read) == len(written) and len(only_events) == 2
    by_key = {(m.topic, m.log_time_ns): m for m in read}
    for topic, type_name, message, log_ns, publish_ns, _ in written:
        got = by_key[(topic, log_ns)]
        assert (got.type_name, got.publish_time_ns) == (type_name, publish_ns)
        assert_same(got.message, message)
    assert only_events[1].message.response[0].message == "switched"


def test_an_existing_bag_directory_is_never_overwritten(tmp_path: Path) -> None:
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "keep.txt").write_text("earlier run")
    with pytest.raises(BagExistsError, match="exists already"):
        BagWriter(tmp_path / "run")
    assert (tmp_path / "run" / "keep.txt").read_text() == "earlier run"


def test_an_unclosed_bag_reads_up_to_the_last_flush(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    String = STORE.types["std_msgs/msg/String"]  # noqa: N806 (a message class)
    writer = BagWriter(tmp_path / "crashed", BagWriterConfig(chunk_size=1 << 20, flush_interval_s=3600))
    channel = writer.add_topic("/chatter", "std_msgs/msg/String")
    for index in range(5):
        data = bytes(STORE.serialize_cdr(String(f"kept {index}"), "std_msgs/msg/String"))
        writer.write(channel, data, index)
    writer.flush()
    writer.write(channel, bytes(STORE.serialize_cdr(String("lost"), "std_msgs/msg/String")), 99)
    # The writer is never closed: the file ends after the flushed chunk, as if the process died.
    with BagReader(tmp_path / "crashed") as reader:
        assert not reader.complete
        assert [m.message.data for m in reader.messages()] == [f"kept {index}" for index in range(5)]
    assert not (tmp_path / "crashed" / "metadata.yaml").exists()
    assert "ends in an incomplete record (EndOfFile)" in caplog.text  # why, also where mcap says nothing


def test_a_damaged_file_is_warned_about_once_however_often_it_is_read(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    writer = BagWriter(tmp_path / "cut", BagWriterConfig(chunk_size=1 << 20, flush_interval_s=3600))
    channel = writer.add_topic("/chatter", "std_msgs/msg/String")
    data = bytes(STORE.serialize_cdr(STORE.types["std_msgs/msg/String"]("kept"), "std_msgs/msg/String"))
    writer.write(channel, data, 1)
    writer.flush()
    writer.write(channel, data, 2)  # never flushed: the file ends in an incomplete record
    for _ in range(3):  # a replay's check, its player and its report each read the bag
        with BagReader(tmp_path / "cut") as reader:
            assert list(reader.topics) == ["/chatter"] and len(list(reader.messages())) == 1
    assert caplog.text.count("was not closed") == 1, caplog.text
    assert caplog.text.count("ends in an incomplete record") == 1, caplog.text


def test_writing_flushes_once_the_flush_interval_has_passed(tmp_path: Path) -> None:
    now = [0.0]
    writer = BagWriter(tmp_path / "run", BagWriterConfig(flush_interval_s=1.0), clock=lambda: now[0])
    channel = writer.add_topic("/chatter", "std_msgs/msg/String")
    data = bytes(STORE.serialize_cdr(STORE.types["std_msgs/msg/String"]("x"), "std_msgs/msg/String"))
    writer.write(channel, data, 1)
    size_before = writer.path.stat().st_size
    now[0] = 1.5
    writer.write(channel, data, 2)
    assert writer.path.stat().st_size > size_before, "the chunk reached the disk"
    writer.close()


def test_a_topic_keeps_one_type(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "run") as writer:
        channel = writer.add_topic("/x", "std_msgs/msg/String")
        assert writer.add_topic("/x", "std_msgs/msg/String") == channel
        with pytest.raises(RuntimeError, match="recorded as std_msgs/msg/String"):
            writer.add_topic("/x", "sensor_msgs/msg/Image")


@pytest.mark.parametrize("config", [{"chunk_size": 0}, {"compression": "gzip"}, {"flush_interval_s": 0.0}])
def test_bad_writer_config_is_refused(config: dict) -> None:
    with pytest.raises(ValueError):
        BagWriterConfig(**config)


def test_qos_yaml_is_empty_without_profiles_and_refuses_unknown_kinds() -> None:
    assert qos_profiles_yaml([]) == ""
    with pytest.raises(ValueError, match="reliability"):
        QosProfile(reliability="sometimes")
