"""The scene node in its own process: list objects, load one, latched ObjectInfo and ground truth."""

from pathlib import Path

import pytest

pytestmark = pytest.mark.graph


def test_scene_lists_loads_and_publishes(start_node, ros_client, tmp_path: Path) -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from vamat_common import conversions
    from vamat_msgs.msg import MaterialLabel, ObjectInfo
    from vamat_msgs.srv import ListObjects, LoadObject

    scene = start_node("vamat_sensors", "scene", params={"object_set": "study63"},
                       env={"VAMAT_CACHE_DIR": str(tmp_path / "cache")})
    listing = ros_client.call(ListObjects, "scene/list_objects", ListObjects.Request(), timeout_s=60)
    assert listing.success, listing.message
    assert len(listing.object_ids) == len(listing.names) == len(listing.categories) == 63
    assert not any(m in " ".join(listing.names + listing.categories)
                   for m in ("ceramic", "iron", "plastic", "polycarbonate", "steel", "wood"))

    refused = ros_client.call(LoadObject, "scene/load_object", LoadObject.Request(object_id="nope"))
    assert not refused.success and "unknown object id" in refused.message

    loaded = ros_client.call(LoadObject, "scene/load_object", LoadObject.Request(object_id="study63_005"))
    assert loaded.success, loaded.message
    assert loaded.object.object_id == "study63_005" and loaded.object.header.frame_id == "object"
    assert not loaded.object.mesh.vertices and loaded.object.bounding_radius_m > 0.01  # mesh: scene/object

    # a late subscriber still gets the current object and its label (transient local)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    objects = ros_client.subscribe(ObjectInfo, "scene/object", latched)
    labels = ros_client.subscribe(MaterialLabel, "scene/ground_truth", latched)
    ros_client.wait_for(lambda: objects and labels, 20.0, "latched scene/object and scene/ground_truth")
    mesh = conversions.msg_to_mesh(objects[-1].mesh)
    assert mesh.is_watertight and objects[-1].bounding_radius_m > 0.01
    assert labels[-1].object_id == "study63_005" and labels[-1].material in (
        "ceramic", "iron", "plastic", "polycarbonate", "steel", "wood")
    assert scene.alive(), scene.log()
