"""The PyBullet TinyRenderer camera: metric depth against trimesh ray casts, lighting, caching."""

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from camera_test_objects import SHAPES, make_object

from vamat_common.geometry import look_at
from vamat_sensors.core.camera_model import CameraPoseError
from vamat_sensors.core.renderer import (
    Renderer,
    RendererConfig,
    sample_light_direction,
    texture_coordinates,
    write_textured_obj,
)
from vamat_sensors.core.scene_object import SceneObject

EYES = [[0.25, -0.15, 0.12], [0.0, 0.05, 0.3], [-0.2, 0.1, -0.1]]


@pytest.fixture(scope="module")
def renderer() -> Iterator[Renderer]:
    with Renderer(RendererConfig(width=160, height=120, vertical_fov_deg=40.0)) as instance:
        yield instance


def ray_cast_depth(obj: SceneObject, renderer: Renderer, pose: np.ndarray) -> np.ndarray:
    """Depth along the optical axis of rays through every pixel centre (CameraInfo K), +inf on a miss."""
    rays = renderer.intrinsics.pixel_rays().reshape(-1, 3)  # z = 1, so a hit's t is its depth
    directions = rays @ pose[:3, :3].T
    origins = np.broadcast_to(pose[:3, 3], directions.shape)
    locations, index, _ = obj.mesh.ray.intersects_location(origins, directions, multiple_hits=False)
    depth = np.full(len(rays), np.inf)
    depth[index] = (locations - pose[:3, 3]) @ pose[:3, 2]
    return depth.reshape(renderer.intrinsics.height, renderer.intrinsics.width)


@pytest.mark.parametrize("shape", sorted(SHAPES))
@pytest.mark.parametrize("eye", EYES)
def test_depth_agrees_with_ray_casts_through_the_same_pixels(renderer: Renderer, shape: str,
                                                              eye: list[float]) -> None:
    obj = make_object(shape)
    pose = look_at(np.array(eye))
    view = renderer.render(obj, pose, seed=0)
    expected = ray_cast_depth(obj, renderer, pose)
    rendered_mask, expected_mask = view.object_mask, np.isfinite(expected)
    assert expected_mask.sum() > 500
    # Masks may differ only where a ray grazes the silhouette.
    assert (rendered_mask ^ expected_mask).sum() <= 0.01 * expected_mask.sum()
    both = rendered_mask & expected_mask
    error_m = np.abs(view.depth_m[both] - expected[both])
    assert np.percentile(error_m, 99) < 1e-3 and np.median(error_m) < 1e-4
    assert np.all(np.isposinf(view.depth_m[~rendered_mask]))


def test_images_have_the_configured_size_and_types(renderer: Renderer) -> None:
    view = renderer.render(make_object("sphere"), look_at(np.array([0.0, -0.3, 0.1])), seed=3)
    assert view.color_rgb.shape == (120, 160, 3) and view.color_rgb.dtype == np.uint8
    assert view.depth_m.shape == (120, 160) and view.depth_m.dtype == np.float32
    assert np.all(view.color_rgb[~view.object_mask] == 255)  # TinyRenderer's background is white
    assert view.color_rgb[view.object_mask].std() > 5  # textured and shaded, not flat


def test_same_seed_gives_identical_bytes_across_renderers(renderer: Renderer) -> None:
    obj, pose = make_object("cup"), look_at(np.array([0.2, 0.2, 0.15]))
    first = renderer.render(obj, pose, seed=42)
    with Renderer(renderer.config) as other:
        second = other.render(obj, pose, seed=42)
    assert first.color_rgb.tobytes() == second.color_rgb.tobytes()
    assert first.depth_m.tobytes() == second.depth_m.tobytes()


def test_different_seeds_change_the_lighting_only(renderer: Renderer) -> None:
    obj, pose = make_object("sphere"), look_at(np.array([0.3, 0.0, 0.1]))
    views = [renderer.render(obj, pose, seed=seed) for seed in range(4)]
    lights = np.array([view.light_direction for view in views])
    assert len({tuple(light) for light in lights.round(6)}) == 4
    for view in views[1:]:
        assert view.depth_m.tobytes() == views[0].depth_m.tobytes()
        assert np.abs(view.color_rgb.astype(int) - views[0].color_rgb).mean() > 1.0


def test_light_comes_from_the_hemisphere_facing_the_camera() -> None:
    rng = np.random.default_rng(7)
    pose = look_at(np.array([0.0, -0.4, 0.3]))
    towards_camera = pose[:3, 3] / np.linalg.norm(pose[:3, 3])
    lights = np.array([sample_light_direction(pose, rng) for _ in range(500)])
    np.testing.assert_allclose(np.linalg.norm(lights, axis=1), 1.0)
    assert np.all(lights @ towards_camera >= 0.0)
    assert 0.4 < np.mean(lights @ towards_camera) < 0.6  # uniform on a hemisphere: mean cosine 1/2


def test_base_colour_tints_the_texture(renderer: Renderer) -> None:
    pose = look_at(np.array([0.3, 0.0, 0.1]))
    red = renderer.render(make_object("box", object_id="red", base_color_rgb=(0.9, 0.1, 0.1)), pose, 0)
    blue = renderer.render(make_object("box", object_id="blue", base_color_rgb=(0.1, 0.1, 0.9)), pose, 0)
    red_mean = red.color_rgb[red.object_mask].mean(axis=0)
    blue_mean = blue.color_rgb[blue.object_mask].mean(axis=0)
    assert red_mean[0] > 2 * red_mean[2] and blue_mean[2] > 2 * blue_mean[0]


def test_switching_objects_and_back_renders_the_same(renderer: Renderer) -> None:
    box, sphere = make_object("box", seed=1), make_object("sphere", seed=2)
    pose = look_at(np.array([0.2, -0.2, 0.2]))
    first = renderer.render(box, pose, 5)
    other = renderer.render(sphere, pose, 5)
    again = renderer.render(box, pose, 5)
    assert first.color_rgb.tobytes() == again.color_rgb.tobytes()
    assert first.depth_m.tobytes() != other.depth_m.tobytes()


def test_an_object_prepared_ahead_renders_as_one_loaded_by_its_first_render(renderer: Renderer) -> None:
    # The camera node prepares each announced object before its first capture is asked for.
    cup, box = make_object("cup", seed=3), make_object("box", seed=4)
    pose = look_at(np.array([0.25, 0.1, 0.2]))
    with Renderer(renderer.config) as ahead:
        ahead.prepare(box)
        ahead.prepare(cup)  # the last one prepared is the one in view
        ahead.prepare(cup)
        prepared = ahead.render(cup, pose, 9)
    with Renderer(renderer.config) as fresh:
        loaded = fresh.render(cup, pose, 9)
    assert prepared.color_rgb.tobytes() == loaded.color_rgb.tobytes()
    assert prepared.depth_m.tobytes() == loaded.depth_m.tobytes()


@pytest.mark.parametrize(("pose", "reason"), [
    (look_at(np.array([0.01, 0.0, 0.0])), "inside"),
    (look_at(np.array([0.3, 0.0, 0.0]), target=(0.6, 0.0, 0.0)), "not looking at the object"),
])
def test_invalid_poses_are_refused(renderer: Renderer, pose: np.ndarray, reason: str) -> None:
    with pytest.raises(CameraPoseError, match=reason):
        renderer.render(make_object("box"), pose, 0)


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_texture_coordinates_are_positive_and_unwrapped_at_the_seam(shape: str) -> None:
    mesh = SHAPES[shape]()
    uv = texture_coordinates(mesh, tile_m=0.1)
    assert uv.shape == (len(mesh.faces), 3, 2) and uv.min() >= 0.0
    face_span = uv.max(axis=1) - uv.min(axis=1)
    edge_m = mesh.edges_unique_length.max()
    assert face_span.max() <= 2.0 * edge_m / 0.1  # no face stretched over the whole texture


def test_textured_obj_has_a_texture_coordinate_per_corner(tmp_path: Path) -> None:
    mesh = SHAPES["box"]()
    path = tmp_path / "box.obj"
    write_textured_obj(mesh, path)
    lines = path.read_text().splitlines()
    kinds = [line.split()[0] for line in lines if line and not line.startswith("#")]
    assert kinds.count("f") == len(mesh.faces) and kinds.count("vt") == 3 * len(mesh.faces)
    assert kinds.count("v") == kinds.count("vn") >= len(mesh.vertices)
