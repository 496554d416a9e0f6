"""Salient pixels, their projection onto the mesh, mesh saliency, and the viewpoint search."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from vamat_attention.core.mesh_saliency import (
    MeshSaliencyConfig,
    depth_saliency,
    mesh_saliency,
    render_vertex_values,
    vertex_mean_curvature,
)
from vamat_attention.core.projection import SurfacePoints, merge_points, project_pixels
from vamat_attention.core.random_sampling import random_surface_points, random_viewpoints
from vamat_attention.core.salient_points import non_maximum_suppression
from vamat_attention.core.viewpoints import candidate_directions, search_viewpoints, visibility_matrix
from vamat_common.geometry import look_at
from vamat_sensors.core.camera_model import PinholeIntrinsics

K = PinholeIntrinsics.from_vertical_fov(96, 96, 45.0).matrix


@pytest.mark.parametrize("window", [1, 5, 12])
@pytest.mark.parametrize("seed", [0, 1])
def test_nms_never_returns_two_points_within_the_window(window: int, seed: int) -> None:
    saliency = np.random.default_rng(seed).random((60, 70))
    pixels, values = non_maximum_suppression(saliency, 40, window)
    assert len(pixels) > 0 and np.all(np.diff(values) <= 0)
    half = window // 2
    for a in range(len(pixels)):
        for b in range(a + 1, len(pixels)):
            assert np.max(np.abs(pixels[a] - pixels[b])) > half
    assert values[0] == saliency.max()


def test_nms_respects_the_mask_and_the_threshold() -> None:
    saliency = np.zeros((20, 20))
    saliency[2, 2], saliency[10, 10], saliency[15, 15] = 1.0, 0.5, 0.01
    mask = np.ones((20, 20), dtype=bool)
    mask[2, 2] = False
    pixels, values = non_maximum_suppression(saliency, 5, 3, mask=mask, min_fraction=0.1)
    assert pixels.tolist() == [[10, 10]] and values.tolist() == [0.5]


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_projected_points_lie_on_the_mesh_and_face_the_camera(projection: str) -> None:
    mesh = trimesh.creation.capsule(height=0.06, radius=0.03)
    pose = look_at(np.array([0.15, -0.1, 0.08]))
    rng = np.random.default_rng(5)
    pixels = rng.integers(30, 66, size=(50, 2))
    points = project_pixels(mesh, pixels, rng.random(50), K, pose, projection)
    assert len(points) > 20
    _, distance, _ = trimesh.proximity.closest_point(mesh, points.points)
    assert distance.max() < 1e-3
    # facing the camera: towards its centre (perspective) or against its axis (parallel rays)
    towards = pose[:3, 3] - points.points if projection == "perspective" else -pose[:3, 2][None, :]
    assert np.all(np.einsum("ij,ij->i", points.normals, np.broadcast_to(towards, points.points.shape)) > 0)
    np.testing.assert_allclose(np.linalg.norm(points.normals, axis=1), 1.0, atol=1e-9)


def test_merge_keeps_the_most_salient_of_nearby_duplicates() -> None:
    points = SurfacePoints(np.array([[0, 0, 0], [0.001, 0, 0], [0.05, 0, 0]], float),
                           np.tile([0.0, 0.0, 1.0], (3, 1)), np.array([0.2, 0.9, 0.5]))
    merged = merge_points(points, 0.004)
    assert merged.saliency.tolist() == [0.9, 0.5]
    np.testing.assert_allclose(merged.points[0], [0.001, 0, 0])


def test_vectorised_viewpoint_score_equals_a_brute_force_loop() -> None:
    """Occlusion between two spheres; the loop uses trimesh's numpy caster along the other direction."""
    mesh = trimesh.util.concatenate([
        trimesh.creation.icosphere(subdivisions=2, radius=0.03).apply_translation((0.04, 0, 0)),
        trimesh.creation.icosphere(subdivisions=2, radius=0.03).apply_translation((-0.04, 0, 0))])
    rng = np.random.default_rng(6)
    faces = rng.choice(len(mesh.faces), 12, replace=False)
    points, normals = mesh.triangles_center[faces], mesh.face_normals[faces]
    eyes = 0.25 * candidate_directions(30.0)
    vectorised = visibility_matrix(mesh, eyes, points, normals)
    caster = trimesh.ray.ray_triangle.RayMeshIntersector(mesh)
    brute = np.zeros_like(vectorised)
    for v, eye in enumerate(eyes):
        for p, (point, normal) in enumerate(zip(points, normals, strict=True)):
            if np.dot(normal, eye - point) <= 0:
                continue
            direction = (point - eye) / np.linalg.norm(point - eye)
            hits, _, _ = caster.intersects_location([eye], [direction], multiple_hits=True)
            nearest = np.min(np.linalg.norm(hits - eye, axis=1)) if len(hits) else np.inf
            brute[v, p] = nearest >= np.linalg.norm(point - eye) - 1e-6
    assert vectorised.sum(axis=1).tolist() == brute.sum(axis=1).tolist()
    assert 0 < vectorised.sum() < vectorised.size  # some occlusion happened


def test_candidate_grid_and_viewpoint_choice() -> None:
    assert len(candidate_directions(5.0)) == 72 * 35 + 2
    mesh = trimesh.creation.box((0.1, 0.06, 0.04))
    top = np.array([[0.0, 0.0, 0.02], [0.03, 0.01, 0.02], [-0.03, -0.01, 0.02]])
    interest = SurfacePoints(top, np.tile([0.0, 0.0, 1.0], (3, 1)), np.ones(3))
    search = search_viewpoints(mesh, interest, 0.3, 3, step_deg=10.0, min_separation_deg=25.0)
    assert search.scores.tolist() == [3.0, 3.0, 3.0]
    directions = search.candidate_directions[search.chosen]
    assert np.all(directions[:, 2] > 0)
    cosines = directions @ directions.T
    assert np.all(cosines[~np.eye(3, dtype=bool)] < np.cos(np.deg2rad(25.0)))
    again = search_viewpoints(mesh, interest, 0.3, 3, step_deg=10.0, min_separation_deg=25.0)
    assert again.chosen.tolist() == search.chosen.tolist()


def test_mesh_saliency_peaks_at_a_planted_bump() -> None:
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    tip = int(np.argmax(mesh.vertices[:, 0]))
    vertices = mesh.vertices.copy()
    near = np.linalg.norm(vertices - vertices[tip], axis=1) < 0.008
    falloff = 1 - np.linalg.norm(vertices[near] - vertices[tip], axis=1) / 0.008
    vertices[near] *= 1.0 + 0.15 * falloff[:, None]
    bumped = trimesh.Trimesh(vertices, mesh.faces, process=False)
    saliency = mesh_saliency(bumped, MeshSaliencyConfig(epsilon_fraction=0.01))
    assert saliency.max() == pytest.approx(1.0)
    assert np.linalg.norm(bumped.vertices[int(np.argmax(saliency))] - bumped.vertices[tip]) < 0.02


def test_rendered_vertex_values_interpolate_on_the_surface() -> None:
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    pose = look_at(np.array([0.0, -0.2, 0.1]))
    image = render_vertex_values(mesh, mesh.vertices[:, 2] + 1.0, K, pose, (96, 96))
    centre = image[48, 48]
    assert image[0, 0] == 0 and 1.0 - 0.05 < centre < 1.0 + 0.05
    assert (image > 0).sum() > 0.1 * image.size


def test_depth_saliency_peaks_at_a_bump_on_a_plane() -> None:
    rows, cols = np.mgrid[0:96, 0:96]
    depth = 0.3 - 0.01 * np.exp(-((rows - 30) ** 2 + (cols - 60) ** 2) / (2 * 3.0**2))
    depth = depth.astype(np.float32)
    depth[:, :5] = np.inf
    saliency = depth_saliency(depth, K)
    row, col = np.unravel_index(int(np.argmax(saliency)), saliency.shape)
    assert abs(row - 30) <= 6 and abs(col - 60) <= 6


def test_random_sampling_is_seeded_and_on_the_sphere_and_surface() -> None:
    mesh = trimesh.creation.box((0.1, 0.06, 0.04))
    poses = random_viewpoints(np.random.default_rng(7), 6, 0.3)
    again = random_viewpoints(np.random.default_rng(7), 6, 0.3)
    assert poses.tobytes() == again.tobytes()
    np.testing.assert_allclose(np.linalg.norm(poses[:, :3, 3], axis=1), 0.3)
    np.testing.assert_allclose(np.einsum("ij,ij->i", poses[:, :3, 2], -poses[:, :3, 3] / 0.3), 1.0, atol=1e-9)
    points = random_surface_points(mesh, np.random.default_rng(8), 6)
    again_points = random_surface_points(mesh, np.random.default_rng(8), 6)
    assert points.points.tobytes() == again_points.points.tobytes()
    _, distance, _ = trimesh.proximity.closest_point(mesh, points.points)
    assert distance.max() < 1e-9 and not points.saliency.any()


@pytest.mark.parametrize("radius", [0.02, 0.05])
def test_vertex_mean_curvature_of_a_sphere_is_one_over_its_radius(radius: float) -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    np.testing.assert_allclose(vertex_mean_curvature(sphere), 1.0 / radius, rtol=0.03)
    inside_out = trimesh.Trimesh(sphere.vertices, sphere.faces[:, ::-1], process=False)
    assert np.all(vertex_mean_curvature(inside_out) < 0)
