"""Before its first episode the orchestrator waits for a classifier of every modality the fusion node fuses.

A sample written before a classifier listens, or before the orchestrator's writer has matched it,
may never reach it (docs/architecture.md, "Start-up and latching"). The orchestrator reads the fusion node's
``modalities`` and waits, bounded, for a subscriber other than the recorder on each of those
sample topics. Here the real scene and fusion nodes run (fusion fusing audio only) and no
attention node, and the one episode never gets past its plan; the test client stands in for
the audio classifier or not.
"""

from __future__ import annotations

import pytest

from vamat_common.qos import CELL_STREAM_INPUT
from vamat_msgs.msg import EpisodeEvent, Sample

WAIT_S = 3.0
ORCHESTRATOR = {"object_ids": ["study63_000"], "strategies": ["random"], "recorder_node": "",
                "wait_for_subscribers_s": WAIT_S, "service_timeout_s": 20.0, "max_attempts": 1}


@pytest.fixture
def fusing_audio(start_node) -> None:
    scene = start_node("vamat_sensors", "scene")
    fusion = start_node("vamat_classify", "fusion", params={"modalities": ["audio"]})
    scene.wait_for_log("ready", 60.0)
    fusion.wait_for_log("fusing", 60.0)


@pytest.mark.graph
def test_without_a_classifier_the_orchestrator_waits_and_names_it(fusing_audio, start_node,
                                                                   ros_client) -> None:
    events = ros_client.subscribe(EpisodeEvent, "/cell/episode", CELL_STREAM_INPUT)
    orchestrator = start_node("vamat_cell", "orchestrator", params=ORCHESTRATOR)
    orchestrator.wait_for_log("starting anyway", 60.0)
    warning = next(line for line in orchestrator.log().splitlines() if "starting anyway" in line)
    assert "('/cell/samples/audio', 'a classifier')" in warning
    assert "vision" not in warning and "touch" not in warning  # fusion fuses audio only
    ros_client.wait_for(lambda: any(e.event == EpisodeEvent.START for e in events), 30.0, "a START")


@pytest.mark.graph
def test_with_the_classifier_listening_the_first_episode_starts_without_waiting(fusing_audio, start_node,
                                                                                ros_client) -> None:
    ros_client.subscribe(Sample, "/cell/samples/audio", CELL_STREAM_INPUT)  # the audio classifier
    events = ros_client.subscribe(EpisodeEvent, "/cell/episode", CELL_STREAM_INPUT)
    orchestrator = start_node("vamat_cell", "orchestrator", params=ORCHESTRATOR)
    orchestrator.wait_for_log("episode 1/1", 60.0)
    ros_client.wait_for(lambda: any(e.event == EpisodeEvent.START for e in events), 30.0, "a START")
    assert "starting anyway" not in orchestrator.log()
