"""Convert between vamat_attention's core types and ROS messages (the package's only message code)."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Vector3
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from vamat_attention.core.planner import Capture, Plan
from vamat_common import conversions
from vamat_msgs.msg import InterestPoints, Viewpoints
from vamat_msgs.srv import CaptureView


def capture_from_response(response: CaptureView.Response) -> Capture:
    """Return the core Capture of a successful camera/capture response."""
    return Capture(rgb=conversions.msg_to_image(response.color),
                   depth_m=conversions.msg_to_image(response.depth),
                   camera_matrix=np.asarray(response.camera_info.k, dtype=np.float64).reshape(3, 3),
                   pose=conversions.pose_to_matrix(response.pose.pose))


def interest_points_msg(plan: Plan, header: Header, episode_id: str) -> InterestPoints:
    msg = InterestPoints(header=header, episode_id=episode_id, strategy=plan.strategy)
    msg.points = [conversions.array_to_point(p) for p in plan.interest.points]
    msg.normals = [conversions.array_to_vector3(n) for n in plan.interest.normals]
    msg.saliency = [float(s) for s in plan.interest.saliency]
    return msg


def viewpoints_msg(plan: Plan, header: Header, episode_id: str) -> Viewpoints:
    msg = Viewpoints(header=header, episode_id=episode_id, strategy=plan.strategy)
    msg.poses = [conversions.matrix_to_pose(pose) for pose in plan.viewpoint_poses]
    msg.scores = [float(s) for s in plan.viewpoint_scores]
    return msg


def _saliency_colour(value: float) -> ColorRGBA:
    """Blue (0) to red (1), opaque."""
    v = float(np.clip(value, 0.0, 1.0))
    return ColorRGBA(r=v, g=0.2 * (1.0 - v), b=1.0 - v, a=1.0)


def plan_markers(plan: Plan, header: Header, sphere_m: float, arrow_m: float) -> MarkerArray:
    """Return markers for RViz/Foxglove: points as spheres coloured by saliency, viewpoint arrows.

    The first marker deletes what an earlier plan drew; arrows start at the camera and point
    along its optical axis.
    """
    markers = [Marker(header=header, action=Marker.DELETEALL)]
    points = Marker(header=header, ns="interest_points", id=0, type=Marker.SPHERE_LIST, action=Marker.ADD)
    points.pose.orientation.w = 1.0
    points.scale = Vector3(x=sphere_m, y=sphere_m, z=sphere_m)
    points.points = [conversions.array_to_point(p) for p in plan.interest.points]
    points.colors = [_saliency_colour(s) for s in plan.interest.saliency]
    markers.append(points)
    for index, pose in enumerate(plan.viewpoint_poses):
        arrow = Marker(header=header, ns="viewpoints", id=index, type=Marker.ARROW, action=Marker.ADD)
        start, end = pose[:3, 3], pose[:3, 3] + arrow_m * pose[:3, 2]
        arrow.points = [Point(x=float(start[0]), y=float(start[1]), z=float(start[2])),
                        Point(x=float(end[0]), y=float(end[1]), z=float(end[2]))]
        arrow.scale = Vector3(x=0.1 * arrow_m, y=0.2 * arrow_m, z=0.3 * arrow_m)
        arrow.color = ColorRGBA(r=0.1, g=0.9, b=0.2, a=1.0)
        markers.append(arrow)
    return MarkerArray(markers=markers)
