"""What every simulated sensor node shares: the object set and current object, safe services.

The camera, tactile and impact-audio simulators each load the object set the scene node uses,
follow ``scene/object`` to know what lies in the cell, and serve one sensing service. A service
built with ``serve`` refuses a request when no object (or another object than the request names)
is loaded, answers any unexpected error as a failure instead of dying, and is recorded through
service introspection.

By default the introspection carries each call's metadata (who, when, which call), not its
contents: a sensor's answer is already on its sensor topic and, as a ``Sample``, on
``cell/samples/*``, and copying its images or audio into the service events as well made a third
copy of every payload (69 of the 182 MB that the episode benchmark's 12 episodes recorded).
"""

from __future__ import annotations

import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node
from rclpy.qos import qos_profile_system_default
from rclpy.service import Service

from vamat_common.announcements import read_announcement, wrong_object
from vamat_common.conversions import ConversionError
from vamat_common.nodes import INTROSPECTION, declare_parameters, release_memory
from vamat_common.parameters import config_from_parameters, described, parameter_table
from vamat_common.qos import LATCHED, SERVICES
from vamat_msgs.msg import ObjectInfo
from vamat_sensors.core.object_library import load_object_set
from vamat_sensors.core.scene_object import SceneObject


@dataclass(frozen=True)
class SimulatedSensorConfig:
    """The parameters every simulated sensor has besides its own; each sensor's config extends it.

    Its fields come first, so a sensor declares them first; a subclass's ``__post_init__`` calls
    this one's before its own checks.
    """

    service_introspection: str = described(
        "metadata", "service events of the sensing service: metadata, contents or off")
    object_set: str = described("study63", "object set name or manifest path; must match the scene node's")

    def __post_init__(self) -> None:
        if self.service_introspection not in INTROSPECTION:
            raise ValueError(f"service_introspection must be one of {', '.join(INTROSPECTION)}, not "
                             f"'{self.service_introspection}'")


class SimulatedSensorNode(Node):
    """A node that simulates a sensor on the object the scene announces."""

    config: SimulatedSensorConfig  # what the node is started with (read-only at run time)

    def __init__(self, node_name: str, config_class: type[SimulatedSensorConfig]) -> None:
        """Declare ``config_class``'s fields as read-only parameters and build ``self.config`` from them."""
        super().__init__(node_name)
        values = declare_parameters(self, parameter_table(config_class))
        self.config = config_from_parameters(config_class, values)
        self.objects: dict[str, SceneObject] = {}
        self.current: SceneObject | None = None
        self._announced = ""  # id of the last object scene/object announced

    def follow_scene(self) -> None:
        """Load the configured object set and track the object that ``scene/object`` announces.

        The announcement is taken raw: this node has the mesh already, and converting it would
        cost milliseconds at the start of every episode.
        """
        self.objects = load_object_set(self.config.object_set)
        self.create_subscription(ObjectInfo, "scene/object", self._on_object, LATCHED, raw=True)

    def on_new_object(self, scene_object: SceneObject) -> None:
        """Prepare for a newly announced object (e.g. start its modal analysis); a hook."""

    def serve(self, srv_type: Any, name: str, handler: Callable[[Any, Any, SceneObject], Any]) -> Service:
        """Create the introspected service ``name``; ``handler(request, response, current_object)``."""

        def callback(request: Any, response: Any) -> Any:
            try:
                if self.current is None:
                    reason = (
                        f"object '{self._announced}' is not in object set '{self.config.object_set}'"
                        if self._announced
                        else "no object loaded (waiting for scene/object)"
                    )
                    return self.refuse(response, reason)
                if reason := wrong_object(request.object_id, self.current.object_id):
                    return self.refuse(response, reason)
                return handler(request, response, self.current)
            except Exception as error:  # a node never dies of a request
                self.get_logger().error(f"{name} failed unexpectedly:\n{traceback.format_exc()}")
                response.success, response.message = False, f"internal error: {error!r}"
                return response

        service = self.create_service(srv_type, name, callback, qos_profile=SERVICES)
        service.configure_introspection(self.get_clock(), qos_profile_system_default,
                                        INTROSPECTION[self.config.service_introspection])
        return service

    def refuse(self, response: Any, reason: str) -> Any:
        """Answer a request with ``success=false`` and the reason, and log it."""
        response.success, response.message = False, reason
        self.get_logger().warning(f"request refused: {reason}")
        return response

    def _on_object(self, data: bytes) -> None:
        try:
            announcement = read_announcement(data)
        except ConversionError as error:
            self.get_logger().error(f"unreadable scene/object announcement ignored: {error}")
            return
        self._announced = announcement.object_id
        scene_object = self.objects.get(announcement.object_id)
        if scene_object is None:
            self.current = None
            self.get_logger().warning(f"scene announced '{announcement.object_id}', which is not in "
                                      f"object set '{self.config.object_set}'")
            return
        if abs(scene_object.bounding_radius_m - announcement.bounding_radius_m) > 1e-6:
            self.get_logger().warning(
                f"'{announcement.object_id}' differs from the scene's "
                f"({scene_object.bounding_radius_m:.4f} m vs {announcement.bounding_radius_m:.4f} m "
                "bounding radius): do the scene and this node load one set?"
            )
        if self.current is not None and self.current.object_id == announcement.object_id:
            return  # announced again (a late-joining subscriber, a reload): nothing changes
        if self.current is not None:  # what probing it built is freed: it is built again if it comes back
            self.objects[self.current.object_id] = self.current.released()
            self.current = None
            release_memory()
        self.current = scene_object
        self.get_logger().info(f"current object: {announcement.object_id} ({announcement.name})")
        self.on_new_object(scene_object)

