"""The attention node: plans where to look, touch and strike on the current object.

``attention/plan`` is a coroutine: it requests every exploration view from ``camera/capture`` at
once and computes each view's feature maps as soon as it arrives, while the camera renders the
next. While it awaits, the executor goes on serving the camera's answers (the client sits in a
reentrant callback group), so it cannot deadlock; a timer bounds the wait. The attention model
runs in the executor's (main) thread, where it runs fastest.
"""

from __future__ import annotations

import sys
import traceback
from dataclasses import dataclass, field

import numpy as np
import trimesh
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import qos_profile_system_default
from rclpy.service_introspection import ServiceIntrospectionState
from sensor_msgs.msg import Image
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from vamat_attention import conversions
from vamat_attention.core.overlay import saliency_overlay
from vamat_attention.core.planner import (
    AttentionPlanner,
    Capture,
    Plan,
    PlannerConfig,
    PlanningError,
    bounding_radius,
)
from vamat_common import conversions as common_conversions
from vamat_common.announcements import read_object_mesh, wrong_object
from vamat_common.conversions import ConversionError
from vamat_common.nodes import declare_parameters, release_memory, spin_node
from vamat_common.parameters import config_from_parameters, described, parameter_table
from vamat_common.qos import LATCHED, SERVICES
from vamat_common.vocabulary import Strategy
from vamat_msgs.msg import InterestPoints, ObjectInfo, Viewpoints
from vamat_msgs.srv import CaptureView, PlanSampling


@dataclass(frozen=True)
class AttentionNodeConfig:
    """What the attention node is started with: its own settings and the planner's."""

    camera_service: str = described("camera/capture", "CaptureView service the exploration views come from")
    capture_timeout_s: float = described(
        10.0, "longest wait for one capture (and for the camera to appear), s")
    frame_id: str = described("object", "frame of the published points, viewpoints and markers")
    planner: PlannerConfig = field(default_factory=PlannerConfig)

    def __post_init__(self) -> None:
        if not self.camera_service or not self.frame_id or self.capture_timeout_s <= 0:
            raise ValueError("camera_service and frame_id must be set and capture_timeout_s > 0")


#: Every parameter: name -> (default, description), from the two configs.
PARAMETERS: dict[str, tuple[object, str]] = {
    **parameter_table(AttentionNodeConfig), **parameter_table(PlannerConfig)}


class AttentionNode(Node):
    """Serves ``attention/plan`` and publishes every plan for visualisation and recording."""

    def __init__(self) -> None:
        super().__init__("attention")
        values = declare_parameters(self, PARAMETERS)
        self.config = config_from_parameters(
            AttentionNodeConfig, values, planner=config_from_parameters(PlannerConfig, values))
        self._planner = AttentionPlanner(self.config.planner)
        self._object: tuple[str, trimesh.Trimesh] | None = None  # (object_id, mesh)

        self._io_group = ReentrantCallbackGroup()  # camera answers and timers, served while a plan awaits
        self.create_subscription(ObjectInfo, "scene/object", self._on_object, LATCHED,
                                 callback_group=self._io_group, raw=True)
        self._camera = self.create_client(CaptureView, self.config.camera_service, qos_profile=SERVICES,
                                          callback_group=self._io_group)
        self._points_pub = self.create_publisher(InterestPoints, "attention/interest_points", LATCHED)
        self._viewpoints_pub = self.create_publisher(Viewpoints, "attention/viewpoints", LATCHED)
        self._markers_pub = self.create_publisher(MarkerArray, "attention/markers", LATCHED)
        self._saliency_pub = self.create_publisher(Image, "attention/saliency", 10)
        self._service = self.create_service(
            PlanSampling, "attention/plan", self._on_plan, qos_profile=SERVICES,
            callback_group=MutuallyExclusiveCallbackGroup())
        self._service.configure_introspection(self.get_clock(), qos_profile_system_default,
                                              ServiceIntrospectionState.CONTENTS)
        self.get_logger().info(f"attention ready: {self.config.planner.exploration_views} exploration views, "
                               f"weights {self.config.planner.weights}, camera {self.config.camera_service}")

    def _on_object(self, data: bytes) -> None:
        """Take the announced object's mesh straight from the bytes (rclpy's message costs milliseconds)."""
        try:
            announcement, mesh = read_object_mesh(data)
        except ConversionError as error:
            self.get_logger().error(f"unreadable scene/object announcement ignored: {error}")
            return
        if self._object is not None and self._object[0] == announcement.object_id and (
                np.array_equal(self._object[1].vertices, mesh.vertices)
                and np.array_equal(self._object[1].faces, mesh.faces)):
            return  # announced again: keep the mesh, and what the planner cached for it
        if self._object is not None:
            self._object = None
            release_memory()
        self._object = (announcement.object_id, mesh)
        self.get_logger().info(f"current object: {announcement.object_id} ({len(mesh.faces)} faces)")

    async def _on_plan(self, request: PlanSampling.Request,
                       response: PlanSampling.Response) -> PlanSampling.Response:
        try:
            return await self._plan(request, response)
        except PlanningError as error:
            response.success, response.message = False, str(error)
            self.get_logger().warning(f"plan refused: {error}")
        except Exception as error:  # a node never dies of a request
            self.get_logger().error(f"plan failed unexpectedly:\n{traceback.format_exc()}")
            response.success, response.message = False, f"internal error: {error!r}"
        return response

    async def _plan(self, request: PlanSampling.Request,
                    response: PlanSampling.Response) -> PlanSampling.Response:
        current = self._object
        if current is None:
            raise PlanningError("no object loaded (waiting for scene/object)")
        object_id, mesh = current
        if reason := wrong_object(request.object_id, object_id):
            raise PlanningError(reason)
        n_views, n_points, seed = int(request.n_views), int(request.n_points), int(request.seed)
        self._planner.check_request(request.strategy, mesh, n_views, n_points)
        if Strategy(request.strategy).traits.salient:  # check_request refused any other strategy
            captures, all_maps = await self._explore(object_id, mesh, seed)
            plan = self._planner.plan_attention(mesh, captures, n_views, n_points, all_maps)
        else:
            plan = self._planner.plan(request.strategy, mesh, n_views, n_points, seed)
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.config.frame_id)
        response.interest_points = conversions.interest_points_msg(plan, header, request.episode_id)
        response.viewpoints = conversions.viewpoints_msg(plan, header, request.episode_id)
        response.feature_names = list(plan.weights)
        response.feature_weights = [float(w) for w in plan.weights.values()]
        response.success = True
        response.message = (f"{plan.strategy} plan for {object_id}: {len(plan.interest)} points, "
                            f"{len(plan.viewpoint_poses)} viewpoints")
        # Published once the answer is out: the overlays and markers are for people and the bag,
        # and the episode's sensing need not wait for them.
        self.executor.create_task(self._publish, plan, header, response, bounding_radius(mesh))
        return response

    async def _explore(self, object_id: str, mesh: object,
                       seed: int) -> tuple[list[Capture], list[dict[str, np.ndarray]]]:
        """Request every exploration view at once; make each view's maps while the next is rendered."""
        timeout = self.config.capture_timeout_s
        if not self._camera.wait_for_service(timeout_sec=timeout):
            raise PlanningError(f"camera service {self.config.camera_service} is not available")
        futures = [self._camera.call_async(CaptureView.Request(
            camera_pose=common_conversions.matrix_to_pose(pose), seed=view_seed, object_id=object_id))
            for pose, view_seed in self._planner.exploration_requests(mesh, seed)]
        self._planner.prepare(mesh)  # while the camera renders the first view
        deadline = self.create_timer(timeout, lambda: [future.cancel() for future in futures],
                                     callback_group=self._io_group)
        captures, all_maps = [], []
        try:
            for future in futures:
                result = await future
                if future.cancelled():
                    raise PlanningError(f"camera did not answer within {timeout} s")
                if result is None or not result.success:
                    raise PlanningError(f"capture failed: {result.message if result else 'no response'}")
                captures.append(conversions.capture_from_response(result))
                all_maps.append(self._planner.view_maps(mesh, captures[-1]))
        finally:
            deadline.cancel()
            self.destroy_timer(deadline)
            for future in futures:
                if not future.done():
                    future.cancel()
                    self._camera.remove_pending_request(future)
        return captures, all_maps

    def _publish(self, plan: Plan, header: Header, response: PlanSampling.Response, radius_m: float) -> None:
        """Publish a plan for people and the bag (a task of its own: an error here must not end the node)."""
        try:
            self._points_pub.publish(response.interest_points)
            self._viewpoints_pub.publish(response.viewpoints)
            self._markers_pub.publish(conversions.plan_markers(plan, header, 0.05 * radius_m, 0.5 * radius_m))
            for view in plan.views:
                overlay = saliency_overlay(view.capture.rgb, view.saliency, view.pixels)
                self._saliency_pub.publish(common_conversions.image_to_msg(overlay, "rgb8", header))
        except Exception:  # a node never dies of a request, nor of showing its answer
            self.get_logger().error(f"publishing the plan failed:\n{traceback.format_exc()}")


def main(args: list[str] | None = None) -> int:
    return spin_node(AttentionNode, args)


if __name__ == "__main__":
    sys.exit(main())
