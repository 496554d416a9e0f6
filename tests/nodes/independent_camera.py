#!/usr/bin/env python3
"""A camera driver written from the graph contract alone, as a third party would write one.

It shares no code with vamat_sensors: it learns the object from ``scene/object`` (ObjectInfo,
transient local), renders colour and depth by ray casting that mesh with trimesh from the
requested optical-frame pose, serves ``camera/capture`` (vamat_msgs/srv/CaptureView) and
publishes each capture on the standard topics, as a RealSense adapter on an arm would:
``camera/color/image_raw`` (rgb8), ``camera/color/camera_info``, ``camera/depth/image_rect_raw``
(32FC1, metres along the optical axis, +inf where nothing is hit) and ``camera/pose``.
"""

from __future__ import annotations

import math
import sys
import traceback

import numpy as np
import rclpy
import trimesh
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_system_default
from rclpy.service_introspection import ServiceIntrospectionState
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from vamat_msgs.msg import ObjectInfo
from vamat_msgs.srv import CaptureView

COLOR_FRAME = "camera_color_optical_frame"
BASE_RGB = np.array([170.0, 160.0, 150.0])  # a neutral surface under a headlight


class IndependentCamera(Node):
    """Ray-casting RGB-D camera serving the cell's camera contract."""

    def __init__(self) -> None:
        super().__init__("camera")
        self.declare_parameter("width", 64)
        self.declare_parameter("height", 64)
        self.declare_parameter("vertical_fov_deg", 45.0)
        self.width = self.get_parameter("width").value
        self.height = self.get_parameter("height").value
        fov = math.radians(self.get_parameter("vertical_fov_deg").value)
        self.focal_px = self.height / 2 / math.tan(fov / 2)
        self.mesh: trimesh.Trimesh | None = None
        self.captures = 0
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(ObjectInfo, "scene/object", self.on_object, latched)
        self.color_pub = self.create_publisher(Image, "camera/color/image_raw", 10)
        self.info_pub = self.create_publisher(CameraInfo, "camera/color/camera_info", 10)
        self.depth_pub = self.create_publisher(Image, "camera/depth/image_rect_raw", 10)
        self.pose_pub = self.create_publisher(PoseStamped, "camera/pose", 10)
        self.service = self.create_service(CaptureView, "camera/capture", self.on_capture)
        self.service.configure_introspection(self.get_clock(), qos_profile_system_default,
                                             ServiceIntrospectionState.CONTENTS)
        self.get_logger().info(f"independent camera ready ({self.width}x{self.height}, "
                               f"ray casting with embree: {trimesh.ray.has_embree})")

    def on_object(self, msg: ObjectInfo) -> None:
        vertices = np.array([[p.x, p.y, p.z] for p in msg.mesh.vertices])
        faces = np.array([t.vertex_indices for t in msg.mesh.triangles], dtype=np.int64)
        self.mesh = trimesh.Trimesh(vertices, faces, process=False)
        self.get_logger().info(f"object {msg.object_id}: {len(faces)} triangles")

    def on_capture(self, request: CaptureView.Request,
                   response: CaptureView.Response) -> CaptureView.Response:
        try:
            if self.mesh is None:
                response.success, response.message = False, "no object announced on scene/object yet"
                return response
            q = request.camera_pose.orientation
            norm = math.sqrt(q.w**2 + q.x**2 + q.y**2 + q.z**2)
            if not 0.9 < norm < 1.1:
                response.success = False
                response.message = f"orientation is not a unit quaternion ({norm:.3f})"
                return response
            return self.capture(request, response)
        except Exception as error:  # a driver never dies of a request
            self.get_logger().error(traceback.format_exc())
            response.success, response.message = False, f"internal error: {error!r}"
            return response

    def capture(self, request: CaptureView.Request,
                response: CaptureView.Response) -> CaptureView.Response:
        pose = request.camera_pose
        q = pose.orientation
        rotation = trimesh.transformations.quaternion_matrix([q.w, q.x, q.y, q.z])[:3, :3]
        origin = np.array([pose.position.x, pose.position.y, pose.position.z])
        v, u = np.mgrid[0:self.height, 0:self.width]
        rays_cam = np.stack([(u + 0.5 - self.width / 2) / self.focal_px,
                             (v + 0.5 - self.height / 2) / self.focal_px,
                             np.ones(u.shape)], axis=-1).reshape(-1, 3)
        directions = rays_cam @ rotation.T
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        origins = np.repeat(origin[None], len(directions), axis=0)
        hits, rays, triangles = self.mesh.ray.intersects_location(origins, directions, multiple_hits=False)
        depth = np.full(len(directions), np.inf, dtype=np.float32)
        depth[rays] = (hits - origin) @ rotation[:, 2]
        rng = np.random.default_rng(request.seed)
        light = rng.uniform(0.85, 1.0)  # what varies per capture: the lamp's brightness
        shade = np.abs(np.einsum("ij,ij->i", self.mesh.face_normals[triangles], directions[rays]))
        color = np.zeros((len(directions), 3), dtype=np.uint8)
        color[rays] = np.clip(BASE_RGB * light * (0.2 + 0.8 * shade[:, None]), 0, 255).astype(np.uint8)

        stamp = self.get_clock().now().to_msg()
        header = Header(stamp=stamp, frame_id=COLOR_FRAME)
        response.color = Image(header=header, height=self.height, width=self.width, encoding="rgb8",
                               is_bigendian=0, step=self.width * 3, data=color.tobytes())
        response.depth = Image(header=header, height=self.height, width=self.width, encoding="32FC1",
                               is_bigendian=0, step=self.width * 4, data=depth.astype("<f4").tobytes())
        info = CameraInfo(header=header, height=self.height, width=self.width, distortion_model="plumb_bob")
        info.d = [0.0] * 5
        info.k = [self.focal_px, 0.0, self.width / 2, 0.0, self.focal_px, self.height / 2, 0.0, 0.0, 1.0]
        info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        info.p = [self.focal_px, 0.0, self.width / 2, 0.0, 0.0, self.focal_px, self.height / 2, 0.0,
                  0.0, 0.0, 1.0, 0.0]
        response.camera_info = info
        response.pose = PoseStamped(header=Header(stamp=stamp, frame_id="object"), pose=pose)
        response.success, response.message = True, "captured by the independent camera"
        self.captures += 1
        for publisher, msg in ((self.color_pub, response.color), (self.info_pub, info),
                               (self.depth_pub, response.depth), (self.pose_pub, response.pose)):
            publisher.publish(msg)
        self.get_logger().info(f"capture {self.captures}: {len(rays)} of {len(directions)} pixels hit")
        return response


def main() -> int:
    rclpy.init(args=sys.argv)
    node = None
    try:
        node = IndependentCamera()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
