"""The sampling plan of an object: attention (captures -> saliency -> points -> viewpoints) or random.

The planner knows nothing of ROS: it gets the mesh and a capture function (camera pose -> colour,
depth, intrinsics), so the node, the demo script and the tests drive the same code.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
import trimesh

from vamat_attention.core.mesh_saliency import (
    MeshSaliencyConfig,
    depth_saliency,
    mesh_saliency,
    render_vertex_values,
)
from vamat_attention.core.projection import PROJECTIONS, SurfacePoints, merge_points, project_pixels
from vamat_attention.core.random_sampling import random_surface_points, random_viewpoints
from vamat_attention.core.saliency import FEATURE_NAMES, SaliencyConfig, combine, conspicuity_maps
from vamat_attention.core.salient_points import non_maximum_suppression
from vamat_attention.core.view_geometry import exploration_poses
from vamat_attention.core.viewpoints import search_viewpoints
from vamat_attention.core.weights import WEIGHT_METHODS, feature_weights
from vamat_common.parameters import described
from vamat_common.surface import accepted_approaches
from vamat_common.text import shown
from vamat_common.vocabulary import PLANNED_STRATEGIES, Strategy

LOGGER = logging.getLogger(__name__)
#: A planned point lies on the surface: it must be within this share of the object's size of it.
PLANNED_TOLERANCE_SHARE = 1e-6
#: Times the random planner draws again for points a sensor would refuse (none on a closed solid).
RANDOM_REDRAWS = 10
#: Where the curvature map comes from: the mesh (Lee et al. on the object model) or the depth image.
CURVATURE_SOURCES = ("mesh", "depth")


class PlanningError(RuntimeError):
    """A plan cannot be made (bad request, nothing salient seen, capture failed)."""


@dataclass(frozen=True)
class Capture:
    """One exploration view as the camera returned it."""

    rgb: np.ndarray  # HxWx3 uint8
    depth_m: np.ndarray  # HxW float32, metres along the optical axis, inf where nothing is hit
    camera_matrix: np.ndarray  # 3x3 pinhole intrinsics K
    pose: np.ndarray  # 4x4 optical frame in the object frame the images were taken from


#: camera pose (4x4, optical frame in the object frame), capture seed -> Capture.
CaptureFn = Callable[[np.ndarray, int], Capture]


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the plan depends on besides the request: the attention node's parameters."""

    exploration_views: int = described(6, "captures taken by the attention strategy before planning")
    exploration_elevations_deg: tuple[float, ...] = described(
        (25.0, -25.0), "elevations cycled over the exploration views, deg")
    view_distance_factor: float = described(
        3.0, "camera distance of exploration and planned views / bounding radius")
    viewpoint_step_deg: float = described(
        5.0, "azimuth and elevation step of the Algorithm 1 candidate grid, deg")
    min_viewpoint_separation_deg: float = described(
        30.0, "chosen viewpoints are at least this far apart, deg")
    nms_window_px: int = described(21, "side of the non-maximum suppression window, px")
    points_per_view: int = described(12, "salient pixels taken from each exploration view")
    min_saliency_fraction: float = described(0.05, "NMS stops below this fraction of a view's peak saliency")
    mask_erosion_px: int = described(
        2, "salient pixels lie at least this far inside the object's silhouette, px")
    merge_distance_m: float = described(
        0.004, "interest points from different views closer than this are fused, m")
    projection: str = described(
        "perspective", "pixel to surface rays: perspective or orthographic (the paper's reading)")
    weights: str = described("ssim", "feature weights: ssim (structural similarity) or equal")
    curvature_source: str = described(
        "mesh", "curvature map from the object mesh (Lee et al.) or from the depth image")
    ssim_iterations: int = described(3, "refinements of the SSIM reference map")
    max_views: int = described(64, "most viewpoints a plan may ask for (Algorithm 1 keeps 4 or 5)")
    max_points: int = described(1000, "most interest points a plan may ask for")
    saliency: SaliencyConfig = field(default_factory=SaliencyConfig)
    mesh: MeshSaliencyConfig = field(default_factory=MeshSaliencyConfig)

    def __post_init__(self) -> None:
        if self.exploration_views < 1 or not self.exploration_elevations_deg:
            raise ValueError("exploration_views >= 1 and at least one elevation required")
        if any(abs(e) > 90 for e in self.exploration_elevations_deg):
            raise ValueError("exploration elevations must lie in [-90, 90] degrees")
        if self.view_distance_factor <= 1.0:
            raise ValueError("view_distance_factor must exceed 1 (cameras outside the object)")
        counts = {"nms_window_px": self.nms_window_px, "points_per_view": self.points_per_view,
                  "ssim_iterations": self.ssim_iterations, "max_views": self.max_views,
                  "max_points": self.max_points}
        if min(counts.values()) < 1:
            raise ValueError(f"{', '.join(counts)} must be >= 1")
        if not 0 <= self.min_saliency_fraction < 1 or self.mask_erosion_px < 0 or self.merge_distance_m < 0:
            raise ValueError("min_saliency_fraction in [0, 1), mask_erosion_px >= 0, merge_distance_m >= 0")
        if self.projection not in PROJECTIONS:
            raise ValueError(f"projection must be one of {PROJECTIONS}")
        if self.weights not in WEIGHT_METHODS:
            raise ValueError(f"weights must be one of {WEIGHT_METHODS}")
        if self.curvature_source not in CURVATURE_SOURCES:
            raise ValueError(f"curvature_source must be one of {CURVATURE_SOURCES}")


@dataclass(frozen=True)
class ViewResult:
    """What the attention model made of one exploration view."""

    capture: Capture
    maps: dict[str, np.ndarray]  # the eight conspicuity maps
    saliency: np.ndarray  # combined map, divided by the largest value over all views
    pixels: np.ndarray  # (N, 2) salient pixels (row, col) chosen by NMS
    pixel_saliency: np.ndarray  # (N,) their saliency


@dataclass(frozen=True)
class Plan:
    """Where to look (viewpoints) and where to touch and strike (interest points)."""

    strategy: str
    interest: SurfacePoints  # the n_points interest points, most salient first
    viewpoint_poses: np.ndarray  # (K, 4, 4)
    viewpoint_scores: np.ndarray  # (K,) interest points visible from each pose
    weights: dict[str, float]  # feature weights used (empty for random)
    views: list[ViewResult]  # exploration views (empty for random)
    timings_s: dict[str, float]  # (capture,) maps, projection, viewpoints


def reachable(mesh: trimesh.Trimesh, points: SurfacePoints) -> SurfacePoints:
    """The points a sensor would accept along their inward normal (the sensors' own check)."""
    tolerance = PLANNED_TOLERANCE_SHARE * float(mesh.scale)
    return points.take(np.flatnonzero(accepted_approaches(mesh, points.points, -points.normals, tolerance)))


def bounding_radius(mesh: trimesh.Trimesh) -> float:
    """Return the radius of the smallest origin-centred sphere holding the mesh."""
    return float(np.linalg.norm(mesh.vertices, axis=1).max())


class AttentionPlanner:
    """Make attention and random plans; caches the mesh saliency of the last mesh seen."""

    def __init__(self, config: PlannerConfig = PlannerConfig()) -> None:
        self.config = config
        self._cached_mesh: trimesh.Trimesh | None = None
        self._cached_saliency: np.ndarray | None = None

    def vertex_saliency(self, mesh: trimesh.Trimesh) -> np.ndarray:
        """Return Lee et al.'s per-vertex saliency of ``mesh`` (computed once per mesh object)."""
        if self._cached_mesh is not mesh:
            self._cached_saliency = mesh_saliency(mesh, self.config.mesh)
            self._cached_mesh = mesh
        return self._cached_saliency

    def prepare(self, mesh: trimesh.Trimesh) -> None:
        """Compute what depends on the mesh alone now (its saliency), e.g. while the first view is taken."""
        if self.config.curvature_source == "mesh":
            self.vertex_saliency(mesh)

    def curvature_map(self, mesh: trimesh.Trimesh, shot: Capture) -> np.ndarray:
        """Return the view's curvature saliency from the configured source."""
        if self.config.curvature_source == "depth":
            return depth_saliency(shot.depth_m, shot.camera_matrix, self.config.mesh)
        return render_vertex_values(mesh, self.vertex_saliency(mesh), shot.camera_matrix, shot.pose,
                                    shot.rgb.shape[:2], self.config.mesh.render_stride_px)

    def plan(self, strategy: str, mesh: trimesh.Trimesh, n_views: int, n_points: int, seed: int,
             capture: CaptureFn | None = None) -> Plan:
        """Return the plan of ``strategy``; raise PlanningError for a request that cannot be planned."""
        self.check_request(strategy, mesh, n_views, n_points)
        if not Strategy(strategy).traits.salient:
            return self.plan_random(mesh, n_views, n_points, seed)
        if capture is None:
            raise PlanningError("the attention strategy needs a camera")
        start = time.perf_counter()
        captures = [capture(pose, view_seed) for pose, view_seed in self.exploration_requests(mesh, seed)]
        capture_s = time.perf_counter() - start
        plan = self.plan_attention(mesh, captures, n_views, n_points)
        return replace(plan, timings_s={"capture": capture_s, **plan.timings_s})

    def check_request(self, strategy: str, mesh: trimesh.Trimesh | None, n_views: int, n_points: int) -> None:
        """Raise PlanningError unless a plan of ``strategy`` can be made on ``mesh``."""
        if strategy not in PLANNED_STRATEGIES:
            raise PlanningError(f"unknown strategy {shown(strategy)}; known: {', '.join(PLANNED_STRATEGIES)}")
        if not (1 <= n_views <= self.config.max_views and 1 <= n_points <= self.config.max_points):
            raise PlanningError(f"n_views must be in [1, {self.config.max_views}] and n_points in "
                                f"[1, {self.config.max_points}] (got {n_views}, {n_points})")
        if mesh is None or len(mesh.faces) == 0:
            raise PlanningError("no object mesh to plan on")

    def exploration_requests(self, mesh: trimesh.Trimesh, seed: int) -> list[tuple[np.ndarray, int]]:
        """Return (camera pose, capture seed) of every exploration view of an attention plan.

        The views do not depend on each other, so a caller may capture them all at once.
        """
        cfg = self.config
        distance = cfg.view_distance_factor * bounding_radius(mesh)
        poses = exploration_poses(cfg.exploration_views, cfg.exploration_elevations_deg, distance)
        return [(pose, (seed + i) % 2**32) for i, pose in enumerate(poses)]

    def plan_random(self, mesh: trimesh.Trimesh, n_views: int, n_points: int, seed: int) -> Plan:
        """Return random viewpoints on the viewing sphere and area-uniform surface points."""
        rng = np.random.default_rng(seed)
        distance = self.config.view_distance_factor * bounding_radius(mesh)
        poses = random_viewpoints(rng, n_views, distance)
        points = reachable(mesh, random_surface_points(mesh, rng, n_points))
        for _ in range(RANDOM_REDRAWS):
            if len(points) == n_points:
                break
            more = reachable(mesh, random_surface_points(mesh, rng, n_points - len(points)))
            points = SurfacePoints.concatenate([points, more])
        if len(points) < n_points:
            raise PlanningError(f"only {len(points)} of {n_points} random points meet the surface as the "
                                "sensors require (is the mesh a closed solid?)")
        return Plan(Strategy.RANDOM, points, poses, np.zeros(n_views), {}, [], {})

    def view_maps(self, mesh: trimesh.Trimesh, shot: Capture) -> dict[str, np.ndarray]:
        """Return the eight conspicuity maps of one exploration view.

        Views are independent until their weights are chosen: a caller may compute each view's
        maps as soon as it is captured, while the next one is being taken.
        """
        return conspicuity_maps(shot.rgb, self.curvature_map(mesh, shot), self.config.saliency)

    def plan_attention(self, mesh: trimesh.Trimesh, captures: list[Capture], n_views: int, n_points: int,
                       all_maps: list[dict[str, np.ndarray]] | None = None) -> Plan:
        """Find the salient points in the exploration ``captures``, then the best viewpoints.

        ``all_maps``: each capture's ``view_maps``, when the caller computed them already.
        """
        self.check_request(Strategy.ATTENTION, mesh, n_views, n_points)
        cfg = self.config
        if not captures or (all_maps is not None and len(all_maps) != len(captures)):
            raise PlanningError("the attention strategy needs exploration views (and one map set each)")
        timings = {"maps": 0.0, "projection": 0.0, "viewpoints": 0.0}
        distance = cfg.view_distance_factor * bounding_radius(mesh)
        start = time.perf_counter()
        if all_maps is None:
            all_maps = [self.view_maps(mesh, shot) for shot in captures]
        weights = feature_weights(cfg.weights, all_maps, cfg.ssim_iterations)
        combined = [combine(maps, weights) for maps in all_maps]
        peak = max(float(s.max()) for s in combined)
        if peak <= 0:
            raise PlanningError("no view shows anything salient (is the object in view?)")
        combined = [s / peak for s in combined]
        timings["maps"] = time.perf_counter() - start

        start = time.perf_counter()
        views, found = [], []
        for shot, maps, saliency in zip(captures, all_maps, combined, strict=True):
            mask = object_mask(shot.depth_m, cfg.mask_erosion_px)
            pixels, values = non_maximum_suppression(saliency, cfg.points_per_view, cfg.nms_window_px,
                                                     mask, cfg.min_saliency_fraction)
            found.append(project_pixels(mesh, pixels, values, shot.camera_matrix, shot.pose, cfg.projection))
            views.append(ViewResult(shot, maps, saliency, pixels, values))
        merged = reachable(mesh, merge_points(SurfacePoints.concatenate(found), cfg.merge_distance_m))
        if len(merged) == 0:
            raise PlanningError("no salient pixel hit the object surface")
        interest = merged.take(np.arange(min(n_points, len(merged))))
        timings["projection"] = time.perf_counter() - start

        start = time.perf_counter()
        search = search_viewpoints(mesh, interest, distance, n_views, cfg.viewpoint_step_deg,
                                   cfg.min_viewpoint_separation_deg)
        timings["viewpoints"] = time.perf_counter() - start
        LOGGER.info("attention plan: %d interest points (%d found), %d viewpoints, timings %s",
                    len(interest), len(merged), len(search.poses), timings)
        return Plan(Strategy.ATTENTION, interest, search.poses, search.scores,
                    {name: weights[name] for name in FEATURE_NAMES}, views, timings)


def object_mask(depth_m: np.ndarray, erosion_px: int) -> np.ndarray:
    """Return where the depth image sees the object, eroded by ``erosion_px`` pixels."""
    valid = np.isfinite(depth_m) & (np.asarray(depth_m) > 0)
    if erosion_px == 0:
        return valid
    kernel = np.ones((2 * erosion_px + 1, 2 * erosion_px + 1), np.uint8)
    return cv2.erode(valid.astype(np.uint8), kernel).astype(bool)
