"""The recorder's write rate on 224x224 rgb8 images, as a ratio to mcap's writer writing the same bytes.

Baseline and candidate run in the same test on the same bytes and settings (chunk size,
compression): ``mcap.writer.Writer.add_message`` straight into a file. ``BagWriter`` adds the
per-message bookkeeping and the periodic flush; the recorder node adds DDS transport and the
rclpy callback on top.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer
from rosbags.typesys import Stores, get_typestore

from vamat_bag.message_definitions import MessageDefinitionSource
from vamat_bag.reader import BagReader
from vamat_bag.writer import COMPRESSIONS, BagWriter, BagWriterConfig

SIDE = 224
COUNT = 300
IMAGE = "sensor_msgs/msg/Image"
CONFIG = BagWriterConfig()  # the recorder's defaults


def image_messages(count: int, seed: int = 0) -> list[bytes]:
    """Serialized rgb8 images: a smooth gradient plus seeded noise, so a compressor has work to do."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    rng = np.random.default_rng(seed)
    ramp = np.add.outer(np.arange(SIDE), np.arange(SIDE)).astype(np.uint8)[..., None].repeat(3, axis=2)
    messages = []
    for index in range(count):
        pixels = ramp + rng.integers(0, 16, size=ramp.shape, dtype=np.uint8)
        stamp = types["builtin_interfaces/msg/Time"](sec=index, nanosec=0)
        header = types["std_msgs/msg/Header"](stamp=stamp, frame_id="camera_color_optical_frame")
        message = types[IMAGE](header=header, height=SIDE, width=SIDE, encoding="rgb8", is_bigendian=0,
                               step=SIDE * 3, data=pixels.reshape(-1))
        messages.append(bytes(store.serialize_cdr(message, IMAGE)))
    return messages


def mcap_direct_rate(path: Path, messages: list[bytes]) -> float:
    """Messages per second of mcap's own writer, with the same schema and settings."""
    definition = MessageDefinitionSource().get(IMAGE)
    start = time.perf_counter()
    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=CONFIG.chunk_size, compression=COMPRESSIONS[CONFIG.compression])
        writer.start(profile="ros2")
        schema = writer.register_schema(IMAGE, definition.encoding, definition.data)
        channel = writer.register_channel("/camera/color/image_raw", "cdr", schema)
        for index, data in enumerate(messages):
            writer.add_message(channel, log_time=index, data=data, publish_time=index)
        writer.finish()
    return len(messages) / (time.perf_counter() - start)


def bag_writer_rate(bag_dir: Path, messages: list[bytes]) -> float:
    start = time.perf_counter()
    with BagWriter(bag_dir, CONFIG) as writer:
        channel = writer.add_topic("/camera/color/image_raw", IMAGE)
        for index, data in enumerate(messages):
            writer.write(channel, data, index, index)
    return len(messages) / (time.perf_counter() - start)


def report(name: str, rate: float, baseline: float, message_bytes: int) -> None:
    print(f"\n{name}: {rate:8.1f} msg/s ({rate * message_bytes / 1e6:6.1f} MB/s); "
          f"mcap writer direct {baseline:8.1f} msg/s; ratio {rate / baseline:.3f}")


@pytest.mark.benchmark
def test_bag_writer_rate_against_mcap_writer(tmp_path: Path) -> None:
    messages = image_messages(COUNT)
    baseline = mcap_direct_rate(tmp_path / "direct.mcap", messages)
    rate = bag_writer_rate(tmp_path / "bag", messages)
    report("BagWriter", rate, baseline, len(messages[0]))
    assert rate / baseline > 0.5


@pytest.mark.benchmark
@pytest.mark.graph
def test_recorder_node_rate_against_mcap_writer(start_node, ros_client, tmp_path: Path) -> None:
    from rclpy.qos import QoSProfile
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Image

    messages = image_messages(COUNT)
    baseline = mcap_direct_rate(tmp_path / "direct.mcap", messages)
    images = [deserialize_message(data, Image) for data in messages]
    publisher = ros_client.node.create_publisher(Image, "/camera/color/image_raw", QoSProfile(depth=COUNT))
    recorder = start_node("vamat_cell", "recorder", params={
        "output_dir": str(tmp_path / "bags"), "run_id": "run",
        "exclude_topics": ["^/rosout$", "^/parameter_events$"]})
    ros_client.wait_for(lambda: publisher.get_subscription_count() > 0, 30, "the recorder to subscribe")
    for image in images:
        publisher.publish(image)
    time.sleep(3.0)  # drain the queue
    assert recorder.stop() == 0, recorder.log()
    with BagReader(tmp_path / "bags" / "run") as reader:
        log_times = [message.log_time_ns for message in reader.messages()]
    assert len(log_times) == COUNT, "every image was recorded"
    rate = (COUNT - 1) / ((max(log_times) - min(log_times)) / 1e9)
    report("recorder node (receive to bag)", rate, baseline, len(messages[0]))
