"""Whole plans on a rendered test object: repeatable with a seed, bad requests refused."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import trimesh
from attention_scenes import make_object, renderer_capture, small_renderer

from vamat_attention.core.planner import AttentionPlanner, Plan, PlannerConfig, PlanningError, reachable
from vamat_attention.core.projection import SurfacePoints
from vamat_attention.core.saliency import FEATURE_NAMES, combine
from vamat_attention.core.weights import ssim, ssim_weights
from vamat_sensors.core.scene_object import SceneObject

CONFIG = PlannerConfig(exploration_views=3, nms_window_px=11, viewpoint_step_deg=10.0)


@pytest.fixture(scope="module")
def scene() -> Iterator[tuple[SceneObject, object]]:
    obj = make_object("mug", seed=1)
    with small_renderer(128) as renderer:
        yield obj, renderer_capture(renderer, obj)


def assert_same_plan(a: Plan, b: Plan) -> None:
    for left, right in [(a.interest.points, b.interest.points), (a.interest.normals, b.interest.normals),
                        (a.interest.saliency, b.interest.saliency), (a.viewpoint_poses, b.viewpoint_poses),
                        (a.viewpoint_scores, b.viewpoint_scores)]:
        assert left.tobytes() == right.tobytes()
    assert a.weights == b.weights


def test_attention_plan_is_repeatable_and_well_formed(scene) -> None:
    obj, capture = scene
    first = AttentionPlanner(CONFIG).plan("attention", obj.mesh, 4, 6, 11, capture)
    second = AttentionPlanner(CONFIG).plan("attention", obj.mesh, 4, 6, 11, capture)
    assert_same_plan(first, second)
    assert len(first.interest) == 6 and len(first.viewpoint_poses) == 4 and len(first.views) == 3
    assert list(first.weights) == list(FEATURE_NAMES) and sum(first.weights.values()) == pytest.approx(1.0)
    assert np.all(np.diff(first.interest.saliency) <= 0) and first.interest.saliency[0] == pytest.approx(1.0)
    _, distance, _ = trimesh.proximity.closest_point(obj.mesh, first.interest.points)
    assert distance.max() < 1e-3
    assert np.all(first.viewpoint_scores >= 1) and np.all(first.viewpoint_scores <= 6)
    assert set(first.timings_s) == {"capture", "maps", "projection", "viewpoints"}


def test_views_captured_first_and_mapped_as_they_arrive_give_the_same_plan(scene) -> None:
    # The attention node requests every exploration view at once and maps each as it arrives.
    obj, capture = scene
    planner = AttentionPlanner(CONFIG)
    requests = planner.exploration_requests(obj.mesh, 11)
    assert [seed for _, seed in requests] == [11, 12, 13]
    planner.prepare(obj.mesh)  # the node does this while the first view is rendered
    prepared = planner.vertex_saliency(obj.mesh)
    assert prepared is planner.vertex_saliency(obj.mesh) and prepared.shape == (len(obj.mesh.vertices),)
    captures = [capture(pose, seed) for pose, seed in requests]
    all_maps = [planner.view_maps(obj.mesh, shot) for shot in captures]
    assert_same_plan(planner.plan_attention(obj.mesh, captures, 4, 6, all_maps),
                     AttentionPlanner(CONFIG).plan("attention", obj.mesh, 4, 6, 11, capture))
    with pytest.raises(PlanningError, match="one map set each"):
        planner.plan_attention(obj.mesh, captures, 4, 6, all_maps[:1])


def test_random_plan_is_repeatable_and_seed_dependent(scene) -> None:
    obj, _ = scene
    planner = AttentionPlanner(CONFIG)
    a, b = planner.plan("random", obj.mesh, 6, 6, 5), planner.plan("random", obj.mesh, 6, 6, 5)
    assert_same_plan(a, b)
    assert planner.plan("random", obj.mesh, 6, 6, 6).interest.points.tobytes() != a.interest.points.tobytes()
    assert a.weights == {} and not a.viewpoint_scores.any()


def test_only_points_a_sensor_accepts_are_planned() -> None:
    box = trimesh.creation.box([0.1, 0.1, 0.1])
    points = np.array([[0.0, 0.0, 0.05], [0.0, 0.0, 0.05], [0.05, 0.0, 0.05], [0.0, 0.0, 0.06]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    kept = reachable(box, SurfacePoints(points, normals, np.arange(4.0)))
    # on the face going in; turned inside out; on an edge into one of its faces; 1 cm off the surface
    np.testing.assert_array_equal(kept.saliency, [0.0, 2.0])


@pytest.mark.parametrize("strategy", ["random", "attention"])
def test_plans_on_every_scene_object_pass_the_sensors_check(scene, strategy: str) -> None:
    obj, capture = scene
    plan = AttentionPlanner(CONFIG).plan(strategy, obj.mesh, 2, 8, 3, capture)
    assert len(reachable(obj.mesh, plan.interest)) == len(plan.interest) > 0


@pytest.mark.parametrize(("strategy", "n_views", "n_points", "reason"), [
    ("saliency", 4, 4, "unknown strategy"),
    ("attention", 0, 4, r"n_views must be in \[1, 64\]"),
    ("random", 4, 0, r"n_points in \[1, 1000\]"),
    ("random", 4, 2**32 - 1, r"got 4, 4294967295"),
    ("random", 65, 4, r"n_views must be in \[1, 64\]"),
])
def test_bad_requests_are_refused(scene, strategy: str, n_views: int, n_points: int, reason: str) -> None:
    obj, capture = scene
    with pytest.raises(PlanningError, match=reason):
        AttentionPlanner(CONFIG).plan(strategy, obj.mesh, n_views, n_points, 0, capture)


def test_a_missing_object_or_camera_is_refused(scene) -> None:
    obj, _ = scene
    with pytest.raises(PlanningError, match="no object"):
        AttentionPlanner(CONFIG).plan("attention", trimesh.Trimesh(), 4, 4, 0, None)
    with pytest.raises(PlanningError, match="needs a camera"):
        AttentionPlanner(CONFIG).plan("attention", obj.mesh, 4, 4, 0, None)


def test_curvature_from_depth_option(scene) -> None:
    obj, capture = scene
    config = PlannerConfig(exploration_views=2, curvature_source="depth", viewpoint_step_deg=15.0)
    plan = AttentionPlanner(config).plan("attention", obj.mesh, 2, 3, 0, capture)
    curvature = plan.views[0].maps["curvature"]
    assert curvature.max() > 0 and not curvature[~np.isfinite(plan.views[0].capture.depth_m)].any()


def test_equal_weights_option(scene) -> None:
    obj, capture = scene
    config = PlannerConfig(exploration_views=2, weights="equal", viewpoint_step_deg=15.0)
    plan = AttentionPlanner(config).plan("attention", obj.mesh, 2, 3, 0, capture)
    assert set(plan.weights.values()) == {1.0 / 8}
    view = plan.views[0]
    expected = combine(view.maps, plan.weights)
    np.testing.assert_allclose(view.saliency * expected.max() / view.saliency.max(), expected, rtol=1e-5)


def test_ssim_weights_favour_maps_that_agree_with_the_consensus() -> None:
    rng = np.random.default_rng(9)
    base = np.zeros((48, 48), np.float32)
    base[10:20, 10:20] = 1.0
    view = {name: base + 0.05 * rng.random((48, 48)).astype(np.float32) for name in FEATURE_NAMES}
    view["symmetry"] = rng.random((48, 48)).astype(np.float32)  # disagrees with the others
    weights = ssim_weights([view])
    assert sum(weights.values()) == pytest.approx(1.0)
    assert weights["symmetry"] < min(w for name, w in weights.items() if name != "symmetry")
    assert ssim(base, base) == pytest.approx(1.0)
    assert weights == ssim_weights([view])
