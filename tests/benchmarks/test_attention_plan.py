"""Benchmark: one full attention plan on a study63 object, exploration captures included.

Captures come from the camera's own renderer in-process (what the camera node runs, without the
ROS transport). Figures are printed as seconds and as ratios against baselines measured in the
same run: the exploration captures alone, and the viewpoint search with trimesh's pure-numpy ray
caster instead of Embree on the same coarse grid.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import trimesh

from vamat_attention.core.planner import AttentionPlanner, Capture, PlannerConfig
from vamat_attention.core.view_geometry import exploration_poses
from vamat_attention.core.viewpoints import candidate_directions, visibility_matrix
from vamat_sensors.core.object_library import load_object_set
from vamat_sensors.core.renderer import Renderer

pytestmark = pytest.mark.benchmark
OBJECT_ID = "study63_040"
RUNS = 3
TARGET_S = 3.0


def test_attention_plan_time_and_breakdown() -> None:
    obj = load_object_set("study63")[OBJECT_ID]
    config = PlannerConfig()
    with Renderer() as renderer:

        def capture(pose: np.ndarray, seed: int) -> Capture:
            shot = renderer.render(obj, pose, seed)
            return Capture(shot.color_rgb, shot.depth_m, renderer.intrinsics.matrix, shot.camera_pose)

        radius = float(np.linalg.norm(obj.mesh.vertices, axis=1).max())
        poses = exploration_poses(config.exploration_views, config.exploration_elevations_deg,
                                  config.view_distance_factor * radius)
        start = time.perf_counter()
        for index, pose in enumerate(poses):
            capture(pose, index)
        captures_only = time.perf_counter() - start

        totals, plans = [], []
        for run in range(RUNS):
            planner = AttentionPlanner(config)  # fresh: mesh saliency is part of every plan
            start = time.perf_counter()
            plans.append(planner.plan("attention", obj.mesh, 4, 6, run, capture))
            totals.append(time.perf_counter() - start)
    best = int(np.argmin(totals))
    timings = plans[best].timings_s

    interest = plans[best].interest
    eyes = config.view_distance_factor * radius * candidate_directions(15.0)
    start = time.perf_counter()
    fast = visibility_matrix(obj.mesh, eyes, interest.points, interest.normals)
    embree_s = time.perf_counter() - start
    slow_mesh = trimesh.Trimesh(obj.mesh.vertices, obj.mesh.faces, process=False,
                                use_embree=False)
    start = time.perf_counter()
    slow = visibility_matrix(slow_mesh, eyes, interest.points, interest.normals)
    numpy_s = time.perf_counter() - start

    print(f"\nattention plan on {OBJECT_ID} ({len(obj.mesh.faces)} faces, {config.exploration_views} "
          f"exploration views of {renderer.config.width}x{renderer.config.height}, "
          f"{len(candidate_directions(config.viewpoint_step_deg))} candidate viewpoints)")
    print(f"  total best of {RUNS}: {totals[best]:.3f} s (runs {', '.join(f'{t:.3f}' for t in totals)}); "
          f"target {TARGET_S} s")
    for name, seconds in timings.items():
        print(f"  {name:11s} {seconds:.3f} s  {seconds / totals[best]:6.1%} of the plan")
    print(f"  baseline, exploration captures alone: {captures_only:.3f} s; plan / captures = "
          f"{totals[best] / captures_only:.1f}x")
    print(f"  visibility on a 15-degree grid ({fast.size} rays): Embree {embree_s:.4f} s, numpy caster "
          f"{numpy_s:.3f} s: {numpy_s / max(embree_s, 1e-9):.0f}x faster")
    assert trimesh.ray.has_embree
    assert np.array_equal(fast.sum(axis=1), slow.sum(axis=1))
    assert totals[best] < TARGET_S
