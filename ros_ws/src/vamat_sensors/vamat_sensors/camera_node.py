"""The simulated RGB-D camera: renders the current object from any requested pose.

A real driver (e.g. a RealSense on an arm) can replace this node: it serves ``camera/capture``
and publishes the standard camera topics; nothing downstream knows the images are rendered.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from vamat_common import conversions
from vamat_common.nodes import spin_node
from vamat_common.parameters import described
from vamat_msgs.srv import CaptureView
from vamat_sensors import camera_conversions
from vamat_sensors.core.camera_model import CameraPoseError
from vamat_sensors.core.renderer import Renderer, RendererConfig, RenderError
from vamat_sensors.core.scene_object import SceneObject
from vamat_sensors.sensor_node import SimulatedSensorConfig, SimulatedSensorNode


@dataclass(frozen=True)
class CameraNodeConfig(SimulatedSensorConfig):
    """What the camera node is started with (read-only): the sensors' common fields, then its own."""

    width: int = described(256, "image width, pixels (ObjectFolder renders 256 x 256; the study crops 224)")
    height: int = described(256, "image height, pixels")
    vertical_fov_deg: float = described(45.0, "vertical field of view, degrees")
    near_m: float = described(0.01, "near clipping distance, m")
    far_m: float = described(10.0, "far clipping distance, m; nothing beyond it is seen (depth +inf)")
    color_frame_id: str = described("camera_color_optical_frame", "frame id of colour images and CameraInfo")
    depth_frame_id: str = described("camera_depth_optical_frame", "frame id of depth images")

    def __post_init__(self) -> None:
        super().__post_init__()
        _ = self.renderer  # RendererConfig refuses bad optics, before the checks below
        if not (self.object_set and self.color_frame_id and self.depth_frame_id):
            raise ValueError("object_set, color_frame_id and depth_frame_id must not be empty")

    @functools.cached_property
    def renderer(self) -> RendererConfig:
        """The optics of every capture."""
        return RendererConfig(width=self.width, height=self.height, vertical_fov_deg=self.vertical_fov_deg,
                              near_m=self.near_m, far_m=self.far_m)


class CameraNode(SimulatedSensorNode):
    """Serves ``camera/capture`` and publishes every capture on the standard camera topics."""

    config: CameraNodeConfig

    def __init__(self) -> None:
        super().__init__("camera", CameraNodeConfig)
        self._renderer = Renderer(self.config.renderer)
        self._color_pub = self.create_publisher(Image, "camera/color/image_raw", 10)
        self._info_pub = self.create_publisher(CameraInfo, "camera/color/camera_info", 10)
        self._depth_pub = self.create_publisher(Image, "camera/depth/image_rect_raw", 10)
        self._pose_pub = self.create_publisher(PoseStamped, "camera/pose", 10)
        self.follow_scene()
        self._service = self.serve(CaptureView, "camera/capture", self._capture)
        self.get_logger().info(
            f"camera ready: {len(self.objects)} objects of '{self.config.object_set}', "
            f"{self.config.renderer.width}x{self.config.renderer.height}, "
            f"{self.config.renderer.vertical_fov_deg} deg vertical field of view")

    def on_new_object(self, scene_object: SceneObject) -> None:
        """Load the new object into the renderer now: the first capture of an episode comes soon."""
        try:
            self._renderer.prepare(scene_object)
        except RenderError as error:  # its captures will fail with the same reason
            self.get_logger().error(f"cannot load {scene_object.object_id} into the renderer: {error}")

    def _capture(self, request: CaptureView.Request, response: CaptureView.Response,
                 current: SceneObject) -> CaptureView.Response:
        try:
            pose = camera_conversions.requested_camera_pose(request.camera_pose)
            view = self._renderer.render(current, pose, int(request.seed))
        except CameraPoseError as error:
            return self.refuse(response, f"invalid camera pose: {error}")
        stamp = self.get_clock().now().to_msg()
        color_header = Header(stamp=stamp, frame_id=self.config.color_frame_id)
        response.color = conversions.image_to_msg(view.color_rgb, "rgb8", color_header)
        response.depth = conversions.image_to_msg(
            view.depth_m, "32FC1", Header(stamp=stamp, frame_id=self.config.depth_frame_id))
        response.camera_info = camera_conversions.camera_info_msg(self._renderer.intrinsics, color_header)
        response.pose = PoseStamped(header=Header(stamp=stamp, frame_id="object"),
                                    pose=conversions.matrix_to_pose(view.camera_pose))
        response.success = True
        response.message = f"captured {current.object_id}"
        self._color_pub.publish(response.color)
        self._info_pub.publish(response.camera_info)
        self._depth_pub.publish(response.depth)
        self._pose_pub.publish(response.pose)
        return response

    def destroy_node(self) -> None:
        self._renderer.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return spin_node(CameraNode, args)
