"""Graph test: the scene and impact_audio nodes as processes, strikes requested from the test process."""

import math
import time

import numpy as np
import pytest
from scene_client import announced_mesh

from vamat_common import conversions
from vamat_msgs.msg import AudioClip
from vamat_msgs.srv import ImpactProbe, LoadObject

OBJECT_ID = "study63_003"  # a ceramic plate: a small model, analysed in a few seconds
DOWN = np.array([0.0, 0.0, -1.0])


def strike_request(point: np.ndarray, direction: np.ndarray = DOWN, force_n: float = 10.0,
                   seed: int = 0) -> ImpactProbe.Request:
    return ImpactProbe.Request(point=conversions.array_to_point(point),
                               direction=conversions.array_to_vector3(direction), force_n=force_n, seed=seed)


def strike_once_ready(ros_client, request: ImpactProbe.Request, timeout_s: float = 120.0):
    """Strike until the node has the object and its modes (both arrive asynchronously)."""
    deadline = time.monotonic() + timeout_s
    while True:
        response = ros_client.call(ImpactProbe, "impact_audio/probe", request, timeout_s=90)
        if response.success or time.monotonic() > deadline:
            return response
        time.sleep(0.2)


@pytest.mark.graph
def test_impact_audio_strikes_the_loaded_object_from_another_process(start_node, ros_client,
                                                                       tmp_path) -> None:
    scene = start_node("vamat_sensors", "scene")
    audio = start_node("vamat_sensors", "impact_audio",
                       params={"cache_dir": str(tmp_path / "modal"), "analysis_wait_s": 5.0})
    clips = ros_client.subscribe(AudioClip, "impact_audio/audio")

    early = ros_client.call(ImpactProbe, "impact_audio/probe", strike_request(np.zeros(3)), timeout_s=90)
    assert not early.success and "no object loaded" in early.message, audio.log()

    loaded = ros_client.call(LoadObject, "scene/load_object", LoadObject.Request(object_id=OBJECT_ID))
    assert loaded.success, scene.log()
    mesh = announced_mesh(ros_client, OBJECT_ID)
    upward = np.flatnonzero(mesh.face_normals[:, 2] > 0.9)
    top = mesh.triangles_center[upward[np.argmax(mesh.triangles_center[upward, 2])]]
    response = strike_once_ready(ros_client, strike_request(top, seed=3))
    assert response.success, response.message + audio.log()
    samples, rate_hz = conversions.msg_to_audio(response.audio)
    assert rate_hz == 44100 and response.audio.channels == 1 and samples.shape == (88200,)
    assert 0.5 < np.abs(samples).max() <= 1.0
    assert response.audio.header.frame_id == "microphone"

    again = ros_client.call(ImpactProbe, "impact_audio/probe", strike_request(top, seed=3))
    assert again.success
    assert np.array_equal(np.asarray(again.audio.samples), np.asarray(response.audio.samples))

    for bad, reason in [
        (strike_request(np.array([math.nan, 0.0, 0.0])), "NaN"),
        (strike_request(top + np.array([0.0, 0.0, 0.05])), "surface"),
        (strike_request(top, -DOWN), "away from the surface"),
        (strike_request(top, force_n=0.0), "force"),
        (strike_request(top, force_n=-1.0), "force"),
        (strike_request(top, force_n=1e4), "force"),
    ]:
        refused = ros_client.call(ImpactProbe, "impact_audio/probe", bad)
        assert not refused.success and reason.lower() in refused.message.lower(), refused.message
    ros_client.wait_for(lambda: len(clips) >= 2, timeout_s=10, what="impact_audio/audio")
    assert audio.alive() and scene.alive(), audio.log()
    assert list((tmp_path / "modal").glob("*.npz")), "the modes were not cached"
