"""The recorder node in a real graph: every topic, a late one, latched data and service events."""

from __future__ import annotations

import importlib.util
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import TEST_NODES

from vamat_bag.reader import BagReader

EVENT = "std_srvs/srv/SetBool_Event"


def load_talker():
    """Import the test talker to share its expected values."""
    spec = importlib.util.spec_from_file_location("recorder_talker", TEST_NODES / "recorder_talker.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.graph
def test_recorder_records_every_topic_and_service_event(start_node, ros_client, tmp_path: Path) -> None:
    from std_srvs.srv import SetBool

    talker_module = load_talker()
    talker = start_node(script=TEST_NODES / "recorder_talker.py", args=["--count", "4"])
    time.sleep(0.5)  # the latched message is out before the recorder exists
    recorder = start_node("vamat_cell", "recorder",
                          params={"output_dir": str(tmp_path / "bags"), "run_id": "run"})
    ros_client.wait_for(lambda: "late stage published" in talker.log(), 30, "the talker's late topic")
    ros_client.wait_for(lambda: ros_client.node.count_subscribers("/switch/_service_event") > 0, 30,
                        "the recorder to subscribe to the service events")
    response = ros_client.call(SetBool, "/switch", SetBool.Request(data=True))
    assert response.success and response.message == "switched on"
    time.sleep(1.0)  # let the events arrive
    assert recorder.stop() == 0, recorder.log()

    bag_dir = tmp_path / "bags" / "run"
    assert (bag_dir / "metadata.yaml").exists(), recorder.log()
    with BagReader(bag_dir) as reader:
        assert reader.complete
        assert reader.topics["/switch/_service_event"] == EVENT
        messages = list(reader.messages())
    by_topic: dict[str, list] = {}
    for message in messages:
        by_topic.setdefault(message.topic, []).append(message)
    expected = talker_module.expected_string
    for topic in ("chatter", "late/chatter"):
        assert [m.message.data for m in by_topic[f"/{topic}"]] == [expected(topic, i) for i in range(4)]
    assert [m.message.data for m in by_topic["/latched"]] == [expected("latched", 0)]
    images = by_topic["/camera/image_raw"]
    assert [m.message.header.stamp.sec for m in images] == list(range(4))
    for index, image in enumerate(images):
        assert (image.message.encoding, image.message.height, image.message.width) == ("rgb8", 6, 8)
        np.testing.assert_array_equal(image.message.data.reshape(6, 8, 3),
                                      talker_module.expected_pixels(index))
        assert image.publish_time_ns <= image.log_time_ns
    events = sorted(by_topic["/switch/_service_event"], key=lambda m: m.message.info.event_type)
    assert [m.message.info.event_type for m in events] == [1, 2]  # REQUEST_RECEIVED, RESPONSE_SENT
    assert [r.data for r in events[0].message.request] == [True]
    assert [(r.success, r.message) for r in events[1].message.response] == [(True, "switched on")]
    assert "recording /late/chatter" in recorder.log()


@pytest.mark.graph
def test_recorder_refuses_an_existing_run(start_node, tmp_path: Path) -> None:
    (tmp_path / "bags" / "run").mkdir(parents=True)
    recorder = start_node("vamat_cell", "recorder",
                          params={"output_dir": str(tmp_path / "bags"), "run_id": "run"})
    recorder.process.wait(timeout=30)
    assert recorder.process.returncode == 2
    assert "exists already" in recorder.log()
    assert not any((tmp_path / "bags" / "run").iterdir())


@pytest.mark.graph
def test_recorder_closes_the_bag_on_sigterm(start_node, tmp_path: Path) -> None:
    recorder = start_node("vamat_cell", "recorder",
                          params={"output_dir": str(tmp_path / "bags"), "run_id": "run"})
    deadline = time.monotonic() + 30
    while "recording /rosout" not in recorder.log() and time.monotonic() < deadline:
        time.sleep(0.1)
    recorder.process.send_signal(signal.SIGTERM)
    assert recorder.process.wait(timeout=30) == 0, recorder.log()
    with BagReader(tmp_path / "bags" / "run") as reader:
        assert reader.complete and "/rosout" in reader.topics
    assert (tmp_path / "bags" / "run" / "metadata.yaml").exists()
