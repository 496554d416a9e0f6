"""Real-driver mode: the shipped RealSense config with an independently written camera in its place.

The launcher runs config/cell_realsense.yaml (classifiers left out, one small episode) with the
simulator package absent from its Python path, as on a robot with real drivers: every sensor is
external, so the launcher starts none of them and waits for them. The test starts
tests/nodes/independent_camera.py, which shares no code with the simulator, a few seconds later
in the same domain, and the simulated scene, touch and audio as stand-ins for their drivers. The
episode must end and the bag must hold that camera's views.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from cell_runs import CellRun
from conftest import TEST_NODES

from vamat_bag.reader import BagReader

REPO = Path(__file__).resolve().parents[2]
REALSENSE_CONFIG = REPO / "ros_ws" / "src" / "vamat_cell" / "config" / "cell_realsense.yaml"
CLASSIFIERS = {"vision_classifier", "touch_classifier", "audio_classifier", "fusion"}
OBJECT_ID = "study63_000"
CAMERA_WIDTH_PX = 48  # the simulated camera renders 256: a view of this width is the independent one
RUN_TIMEOUT_S = 400.0

#: The simulated sensors the test starts itself, as drivers: name -> what the launcher waits for.
DRIVERS = {"scene": ["scene/list_objects", "scene/load_object"], "tactile": ["tactile/probe"],
           "impact_audio": ["impact_audio/probe"]}
SENSOR_NODES = ["vamat_sensors.scene_node", "vamat_sensors.tactile_node", "vamat_sensors.impact_audio_node",
                "vamat_attention.attention_node"]
MISSING = [module for module in SENSOR_NODES if importlib.util.find_spec(module) is None]


def realsense_cell_without_classifiers(path: Path) -> Path:
    """Write the shipped RealSense cell with the classifiers left out and one small episode."""
    config = yaml.safe_load(REALSENSE_CONFIG.read_text())
    nodes = [node for node in config["cell"]["nodes"] if node["name"] not in CLASSIFIERS]
    nodes = [{"name": node["name"], "external": True, "wait_for_services": DRIVERS[node["name"]]}
             if node["name"] in DRIVERS else node for node in nodes]
    for node in nodes:
        if node["name"] == "orchestrator":
            node["overrides"] = {"object_ids": [OBJECT_ID], "strategies": ["random"], "random_views": 2,
                                 "random_points": 2, "wait_for_decision": False}
    config["cell"]["nodes"] = nodes
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def without_simulator(env: dict[str, str]) -> dict[str, str]:
    """Return ``env`` with the simulator package (vamat_sensors) removed from the Python path."""
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if Path(p).name != "vamat_sensors"]
    return {**env, "PYTHONPATH": os.pathsep.join(paths)}


@pytest.mark.graph
@pytest.mark.skipif(bool(MISSING), reason=f"sensor nodes not written yet: {MISSING}")
def test_the_cell_runs_with_an_independent_camera_and_no_simulator(start_node, ros_domain: int,
                                                                   tmp_path: Path) -> None:
    env = without_simulator(dict(os.environ))
    probe = subprocess.run([sys.executable, "-c", "import vamat_sensors"], env=env, capture_output=True)
    assert probe.returncode != 0, "vamat_sensors is still importable: the test would prove nothing"
    config = realsense_cell_without_classifiers(tmp_path / "cell.yaml")
    cell = CellRun(tmp_path, ["--config", str(config), "--run-id", "driver", "--domain-id", str(ros_domain)],
                   env=env)
    time.sleep(3.0)  # the launcher must wait for drivers that come up after it
    drivers = [start_node("vamat_sensors", name) for name in DRIVERS]
    camera = start_node(script=TEST_NODES / "independent_camera.py",
                        params={"width": CAMERA_WIDTH_PX, "height": CAMERA_WIDTH_PX})
    code = cell.finish(RUN_TIMEOUT_S)
    output = cell.output()
    assert code == 0, "\n".join([output, camera.log(), *(driver.log() for driver in drivers)])
    assert not any(f"started {name}" in output for name in ("camera", *DRIVERS))  # all external

    with BagReader(tmp_path / "bags" / "driver") as reader:
        events = [m.message for m in reader.messages(["/cell/episode"])]
        views = [m.message for m in reader.messages(["/cell/samples/vision"])]
        captures = [m.message for m in reader.messages(["/camera/capture/_service_event"])]
    episode = f"{OBJECT_ID}:random"
    assert [(e.episode_id, e.event) for e in events] == [(episode, 0), (episode, 1)], output
    assert len(views) == 2
    assert all((view.image.width, view.image.encoding) == (CAMERA_WIDTH_PX, "rgb8") for view in views)
    assert any(response.message == "captured by the independent camera"
               for event in captures for response in event.response)
    assert "capture 2:" in camera.log()


@pytest.mark.graph
def test_the_independent_camera_serves_the_capture_contract(start_node, ros_client) -> None:
    import numpy as np
    import trimesh
    from geometry_msgs.msg import Pose
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from vamat_common import conversions
    from vamat_msgs.msg import ObjectInfo
    from vamat_msgs.srv import CaptureView

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    announce = ros_client.node.create_publisher(ObjectInfo, "/scene/object", latched)
    box = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    announce.publish(ObjectInfo(object_id="box", mesh=conversions.mesh_to_msg(box), bounding_radius_m=0.18))
    camera = start_node(script=TEST_NODES / "independent_camera.py", params={"width": 32, "height": 32})
    ros_client.wait_for(lambda: "object box" in camera.log(), 30, "the camera to receive the object")

    above = Pose()  # 0.5 m above the box, looking down: optical z = -z, x = x, y = -y
    above.position.z = 0.5
    above.orientation.w, above.orientation.x = 0.0, 1.0
    response = ros_client.call(CaptureView, "/camera/capture", CaptureView.Request(camera_pose=above, seed=3))
    assert response.success, response.message
    depth = conversions.msg_to_image(response.depth)
    color = conversions.msg_to_image(response.color)
    assert (response.color.encoding, response.depth.encoding) == ("rgb8", "32FC1")
    assert response.color.header.frame_id == "camera_color_optical_frame"
    np.testing.assert_allclose(depth[14:18, 14:18], 0.4, atol=1e-5)  # the top face, 0.4 m ahead
    assert np.isinf(depth[0, 0]) and not color[0, 0].any()  # nothing in the corner
    assert response.camera_info.k[0] == pytest.approx(16 / np.tan(np.radians(22.5)))

    bad = Pose()
    bad.orientation.w = 0.0
    refused = ros_client.call(CaptureView, "/camera/capture", CaptureView.Request(camera_pose=bad))
    assert not refused.success and "unit quaternion" in refused.message
