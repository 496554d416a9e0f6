"""The scene: holds the object set and places one object at a time in the cell.

``scene/list_objects`` tells the ids, names and categories of the set (never the materials);
``scene/load_object`` places an object, announced on ``scene/object`` (with its mesh) for the
simulators and the attention model, and its material on ``scene/ground_truth`` for the recorder
only. Both topics are transient-local, so late joiners get the current object.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass

from rclpy.node import Node
from rclpy.qos import qos_profile_system_default
from rclpy.service_introspection import ServiceIntrospectionState
from shape_msgs.msg import Mesh
from std_msgs.msg import Header

from vamat_common import conversions
from vamat_common.nodes import declare_parameters, spin_node
from vamat_common.parameters import config_from_parameters, described, parameter_table
from vamat_common.qos import LATCHED, SERVICES
from vamat_common.text import shown
from vamat_msgs.msg import MaterialLabel, ObjectInfo
from vamat_msgs.srv import ListObjects, LoadObject
from vamat_sensors import scene_conversions
from vamat_sensors.core.object_library import load_object_set


@dataclass(frozen=True)
class SceneNodeConfig:
    """What the scene node is started with (read-only at run time)."""

    object_set: str = described(
        "study63", "object set: packaged name (study63, pybullet_examples) or manifest path")
    frame_id: str = described("object", "frame id of the object and its mesh")
    initial_object: str = described("", "object id to load at start-up; empty to wait for scene/load_object")
    use_mesh_cache: bool = described(True, "cache generated meshes under $VAMAT_CACHE_DIR or ~/.cache/vamat")

    def __post_init__(self) -> None:
        if not (self.object_set and self.frame_id):
            raise ValueError("object_set and frame_id must not be empty")


class SceneNode(Node):
    """Serves the object set and publishes the current object and its ground truth."""

    def __init__(self) -> None:
        super().__init__("scene")
        values = declare_parameters(self, parameter_table(SceneNodeConfig))
        self.config: SceneNodeConfig = config_from_parameters(SceneNodeConfig, values)
        self._objects = load_object_set(self.config.object_set, use_cache=self.config.use_mesh_cache)
        repaired = [obj for obj in self._objects.values() if obj.repairs]
        for scene_object in repaired:
            for note in scene_object.repairs:
                self.get_logger().info(f"{scene_object.object_id}: mesh repaired: {note}")
        if repaired:  # routine for scans and decompositions: one line, the notes at info level
            self.get_logger().warning(f"{len(repaired)} of {len(self._objects)} meshes of "
                                      f"'{self.config.object_set}' were repaired on loading")

        self._mesh_msg: tuple[str, Mesh] | None = None  # the object in the cell and its mesh message
        self._object_pub = self.create_publisher(ObjectInfo, "scene/object", LATCHED)
        self._truth_pub = self.create_publisher(MaterialLabel, "scene/ground_truth", LATCHED)
        self._services = [
            self.create_service(ListObjects, "scene/list_objects", self._on_list, qos_profile=SERVICES),
            self.create_service(LoadObject, "scene/load_object", self._on_load, qos_profile=SERVICES),
        ]
        for service in self._services:
            service.configure_introspection(self.get_clock(), qos_profile_system_default,
                                            ServiceIntrospectionState.CONTENTS)
        self.get_logger().info(f"scene ready: {len(self._objects)} objects of '{self.config.object_set}'")
        if self.config.initial_object:
            message = self._load(self.config.initial_object)
            if message is not None:
                raise ValueError(f"initial_object: {message}")

    def _on_list(self, request: ListObjects.Request, response: ListObjects.Response) -> ListObjects.Response:
        objects = list(self._objects.values())
        response.object_ids = [o.object_id for o in objects]
        response.names = [o.name for o in objects]
        response.categories = [o.category for o in objects]
        response.success, response.message = True, f"{len(objects)} objects in '{self.config.object_set}'"
        return response

    def _on_load(self, request: LoadObject.Request, response: LoadObject.Response) -> LoadObject.Response:
        try:
            message = self._load(request.object_id, response)
        except Exception as error:  # a node never dies of a request
            self.get_logger().error(f"load_object failed unexpectedly:\n{traceback.format_exc()}")
            response.success, response.message = False, f"internal error: {error!r}"
            return response
        if message is not None:
            self.get_logger().warning(f"load_object refused: {message}")
            response.success, response.message = False, message
        return response

    def _load(self, object_id: str, response: LoadObject.Response | None = None) -> str | None:
        """Publish an object and its label; return why not if the id is unknown."""
        scene_object = self._objects.get(object_id)
        if scene_object is None:
            return (f"unknown object id {shown(object_id)}: object set '{self.config.object_set}' has "
                    f"{len(self._objects)} objects (see scene/list_objects)")
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.config.frame_id)
        if self._mesh_msg is None or self._mesh_msg[0] != object_id:  # only the object in the cell's
            self._mesh_msg = (object_id, conversions.mesh_to_msg(scene_object.mesh))
        info = scene_conversions.object_info_msg(scene_object, header, self._mesh_msg[1])
        self._truth_pub.publish(scene_conversions.material_label_msg(scene_object, header))
        self._object_pub.publish(info)
        self.get_logger().info(f"loaded {object_id} ({scene_object.name}, {scene_object.category})")
        if response is not None:
            # The mesh goes out once, on scene/object; in the answer (and its service event) it
            # would cost the server and the caller 10 to 20 ms of (de)serializing per load.
            response.success, response.message = True, f"loaded {object_id}"
            response.object = scene_conversions.object_info_msg(scene_object, header, Mesh())
        return None


def main(args: list[str] | None = None) -> int:
    return spin_node(SceneNode, args)
