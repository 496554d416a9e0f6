"""With ``start_on_trigger`` every episode waits until ``orchestrator/start_episode`` is called.

A person puts each object in front of real sensors before it is explored, and the episode
benchmark runs its own in-process work between the graph's episodes. Only the scene runs here,
so each episode loads its object and is aborted at its plan (no attention node): its START
shows when it began.
"""

from __future__ import annotations

import time

import pytest
from std_srvs.srv import Trigger

from vamat_common.qos import CELL_STREAM_INPUT
from vamat_msgs.msg import EpisodeEvent

OBJECTS = ["study63_000", "study63_001"]
ORCHESTRATOR = {"object_ids": OBJECTS, "strategies": ["random"], "recorder_node": "", "fusion_node": "",
                "wait_for_decision": False, "wait_for_subscribers_s": 1.0, "service_timeout_s": 5.0,
                "max_attempts": 1, "start_on_trigger": True}
SERVICE = "/orchestrator/start_episode"
QUIET_S = 1.5  # how long an untriggered episode is watched for not starting


def started(events: list[EpisodeEvent]) -> list[str]:
    return [event.object_id for event in events if event.event == EpisodeEvent.START]


def finished(events: list[EpisodeEvent]) -> list[str]:
    return [event.object_id for event in events if event.event in (EpisodeEvent.END, EpisodeEvent.ABORT)]


@pytest.mark.graph
def test_each_episode_starts_when_triggered_and_only_then(start_node, ros_client) -> None:
    scene = start_node("vamat_sensors", "scene")
    scene.wait_for_log("ready", 60.0)
    events = ros_client.subscribe(EpisodeEvent, "/cell/episode", CELL_STREAM_INPUT)
    orchestrator = start_node("vamat_cell", "orchestrator", params=ORCHESTRATOR)
    orchestrator.wait_for_log("episode 1/2 (study63_000:random) waits", 60.0)
    client = ros_client.node.create_client(Trigger, SERVICE)
    assert client.wait_for_service(timeout_sec=30.0)
    time.sleep(QUIET_S)  # also lets the server match our reader: an answer sent before that is lost
    assert started(events) == []

    first = ros_client.answer(client.call_async(Trigger.Request()), SERVICE)
    again = ros_client.answer(client.call_async(Trigger.Request()), SERVICE)  # its plan waits 5 s
    assert first.success and first.message == "starting study63_000:random"
    assert not again.success and "no episode is waiting" in again.message
    ros_client.wait_for(lambda: finished(events) == OBJECTS[:1], 30.0, "the first episode's end")

    orchestrator.wait_for_log("episode 2/2 (study63_001:random) waits", 30.0)
    time.sleep(QUIET_S)
    assert started(events) == OBJECTS[:1]
    assert ros_client.answer(client.call_async(Trigger.Request()), SERVICE).success
    ros_client.wait_for(lambda: finished(events) == OBJECTS, 30.0, "the second episode's end")
    assert started(events) == OBJECTS
    assert orchestrator.process.wait(timeout=30) == 0  # the run is over: it exits by itself
