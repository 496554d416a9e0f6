"""Graph test: the scene and tactile nodes as processes, probes requested from the test process."""

import math
import time
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory
from scene_client import announced_mesh
from sensor_msgs.msg import Image
from service_msgs.msg import ServiceEventInfo

from vamat_common import conversions
from vamat_msgs.srv import LoadObject, TactileProbe

pytest.importorskip("vamat_sensors.core.probe_request",
                    reason="the tactile node validates probes with core/probe_request.py (issue 4)")

OBJECT_ID = "study63_001"
DOWN = np.array([0.0, 0.0, -1.0])
ALONG_NORMAL = np.zeros(3)  # the service's convention: zero approaches along the inward normal


def probe_request(point: np.ndarray, direction: np.ndarray = ALONG_NORMAL, force_n: float = 5.0,
                  seed: int = 0) -> TactileProbe.Request:
    return TactileProbe.Request(point=conversions.array_to_point(point),
                                direction=conversions.array_to_vector3(direction), force_n=force_n, seed=seed)


def probe_once_announced(ros_client, request: TactileProbe.Request, timeout_s: float = 20.0):
    """Probe until the tactile node has received scene/object (it arrives asynchronously)."""
    deadline = time.monotonic() + timeout_s
    while True:
        response = ros_client.call(TactileProbe, "tactile/probe", request)
        if response.success or time.monotonic() > deadline:
            return response
        time.sleep(0.1)


@pytest.mark.graph
def test_tactile_probes_the_loaded_object_from_another_process(start_node, ros_client) -> None:
    scene = start_node("vamat_sensors", "scene")
    tactile = start_node("vamat_sensors", "tactile")
    images = ros_client.subscribe(Image, "tactile/image_raw")

    early = ros_client.call(TactileProbe, "tactile/probe", probe_request(np.zeros(3)), timeout_s=90)
    assert not early.success and "no object loaded" in early.message, tactile.log()

    loaded = ros_client.call(LoadObject, "scene/load_object", LoadObject.Request(object_id=OBJECT_ID))
    assert loaded.success, scene.log()
    top = highest_upward_face(announced_mesh(ros_client, OBJECT_ID))
    response = probe_once_announced(ros_client, probe_request(top, DOWN, seed=3))
    assert response.success, response.message + tactile.log()
    image = conversions.msg_to_image(response.image)
    assert response.image.encoding == "rgb8" and image.shape == (160, 120, 3)
    assert response.image.header.frame_id == "digit_optical_frame"
    assert response.contact and 0.0 < response.press_depth_m <= 0.005

    again = ros_client.call(TactileProbe, "tactile/probe", probe_request(top, DOWN, seed=3))
    assert again.success and bytes(again.image.data) == bytes(response.image.data)

    for bad, reason in [
        (probe_request(np.array([math.nan, 0.0, 0.0])), "NaN"),
        (probe_request(top + np.array([0.0, 0.0, 0.05])), "surface"),
        (probe_request(top, -DOWN), "away from the surface"),
        (probe_request(top, force_n=0.0), "force"),
        (probe_request(top, force_n=-1.0), "force"),
        (probe_request(top, force_n=1e4), "force"),
    ]:
        refused = ros_client.call(TactileProbe, "tactile/probe", bad)
        assert not refused.success and reason.lower() in refused.message.lower(), refused.message
    ros_client.wait_for(lambda: len(images) >= 2, timeout_s=10, what="tactile/image_raw")
    assert tactile.alive() and scene.alive(), tactile.log()


def highest_upward_face(mesh) -> np.ndarray:
    upward = np.flatnonzero(mesh.face_normals[:, 2] > 0.9)
    return mesh.triangles_center[upward[np.argmax(mesh.triangles_center[upward, 2])]]


@pytest.mark.graph
def test_the_qvga_configuration_streams_the_digits_320_by_240(start_node, ros_client) -> None:
    qvga = Path(get_package_share_directory("vamat_sensors")) / "config" / "tactile_qvga.yaml"
    scene = start_node("vamat_sensors", "scene")
    tactile = start_node("vamat_sensors", "tactile", params_file=qvga)
    loaded = ros_client.call(LoadObject, "scene/load_object", LoadObject.Request(object_id=OBJECT_ID),
                             timeout_s=90)
    assert loaded.success, scene.log()
    top = highest_upward_face(announced_mesh(ros_client, OBJECT_ID))
    response = probe_once_announced(ros_client, probe_request(top, DOWN, seed=3))
    assert response.success, response.message + tactile.log()
    assert conversions.msg_to_image(response.image).shape == (320, 240, 3) and response.contact


@pytest.mark.graph
@pytest.mark.parametrize("introspection", ["metadata", "contents"])
def test_the_sensing_service_records_metadata_unless_told_contents(start_node, ros_client,
                                                                   introspection: str) -> None:
    params = {} if introspection == "metadata" else {"service_introspection": introspection}
    tactile = start_node("vamat_sensors", "tactile", params=params)
    events = ros_client.subscribe(TactileProbe.Event, "tactile/probe/_service_event")
    deadline = time.monotonic() + 30
    while len(events) < 2:  # events are volatile: calls before our reader matched go unseen
        assert time.monotonic() < deadline, f"no service events within 30 s:\n{tactile.log()}"
        refused = ros_client.call(TactileProbe, "tactile/probe", probe_request(np.zeros(3)), timeout_s=90)
        assert not refused.success, tactile.log()
        time.sleep(0.2)
    assert {event.info.event_type for event in events} == {ServiceEventInfo.REQUEST_RECEIVED,
                                                           ServiceEventInfo.RESPONSE_SENT}
    if introspection == "metadata":  # the payload is on tactile/image_raw and in the sample, not here
        assert all(not event.request and not event.response for event in events)
    else:
        assert {response.message for event in events for response in event.response} == {refused.message}


@pytest.mark.graph
def test_an_unknown_introspection_setting_stops_the_node_with_its_name(start_node) -> None:
    tactile = start_node("vamat_sensors", "tactile", params={"service_introspection": "everything"})
    deadline = time.monotonic() + 60
    while tactile.alive() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not tactile.alive()
    assert "service_introspection must be one of metadata, contents, off" in tactile.log()
