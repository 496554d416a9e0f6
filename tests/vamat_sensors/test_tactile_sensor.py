"""The DIGIT-like tactile simulator on meshes: geometry, force, texture, determinism."""

import itertools

import cv2
import numpy as np
import pytest
import trimesh
from camera_test_objects import make_object

from vamat_sensors.core.gel import pixel_grid
from vamat_sensors.core.scene_object import SurfaceTexture
from vamat_sensors.core.surface_relief import relief_waves
from vamat_sensors.core.tactile import TactileConfig, TactileSensor, sensor_rotation
from vamat_sensors.core.tactile_shading import ShadingConfig

BOX = trimesh.creation.box((0.10, 0.08, 0.06))  # faces at x = +-0.05, y = +-0.04, z = +-0.03
GLAZE = SurfaceTexture("glaze", 5e-8, 0.3e-3, 0.05, 4)
GRAIN = SurfaceTexture("grain", 20e-6, 1.0e-3, 0.85, 3)
#: Where a box's face, edge and corner are probed: point, approach direction.
PLACES = {
    "face": ((0.01, 0.0, 0.03), (0.0, 0.0, -1.0)),
    "edge": ((0.02, 0.04, 0.03), (0.0, -1.0, -1.0)),
    "corner": ((0.05, 0.04, 0.03), (-1.0, -1.0, -1.0)),
}


@pytest.fixture(scope="module")
def sensor() -> TactileSensor:
    return TactileSensor()


@pytest.fixture(scope="module")
def quiet_sensor() -> TactileSensor:
    """A sensor without pixel noise, to measure what the gel shows."""
    return TactileSensor(TactileConfig(shading=ShadingConfig(noise_std=0.0)))


def probe(sensor: TactileSensor, place: str, force_n: float = 5.0, surface: SurfaceTexture = GLAZE,
          seed: int = 0):
    point, direction = PLACES[place]
    return sensor.probe(BOX, surface, np.array(point), np.array(direction), force_n, seed)


@pytest.mark.parametrize("direction", [(0, 0, 1), (0, 0, -1), (1, 0, 0), (0.3, -0.2, 0.9), (1, 1, -1)])
def test_sensor_frame_is_right_handed_with_z_along_the_approach(direction: tuple[float, ...]) -> None:
    rotation = sensor_rotation(np.array(direction, dtype=float))
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(rotation[:, 2], np.array(direction) / np.linalg.norm(direction))


def test_image_is_digit_sized_rgb8(sensor: TactileSensor) -> None:
    reading = probe(sensor, "face")
    assert reading.image.shape == (160, 120, 3) and reading.image.dtype == np.uint8
    assert reading.contact


@pytest.mark.parametrize("place", ["face", "edge", "corner"])
def test_contact_area_and_press_depth_grow_with_force(sensor: TactileSensor, place: str) -> None:
    readings = [probe(sensor, place, force_n) for force_n in (0.5, 2.0, 8.0)]
    areas = [reading.contact_area_m2 for reading in readings]
    depths = [reading.press_depth_m for reading in readings]
    assert areas[0] < areas[1] < areas[2]
    assert depths[0] < depths[1] < depths[2]
    assert all(reading.force_n == pytest.approx(force_n, rel=1e-6)
               for reading, force_n in zip(readings, (0.5, 2.0, 8.0), strict=True))


def test_face_edge_and_corner_look_different(sensor: TactileSensor) -> None:
    readings = {place: probe(sensor, place) for place in PLACES}
    areas = {place: reading.contact_area_m2 for place, reading in readings.items()}
    depths = {place: reading.press_depth_m for place, reading in readings.items()}
    # The same force spreads over less gel on an edge, less still on a corner, which sinks deeper.
    assert areas["face"] > 2 * areas["edge"] > 2 * areas["corner"]
    assert depths["face"] < depths["edge"] < depths["corner"]
    for first, second in itertools.combinations(PLACES, 2):
        overlap = (readings[first].contact_mask & readings[second].contact_mask).sum()
        union = (readings[first].contact_mask | readings[second].contact_mask).sum()
        assert overlap / union < 0.5, f"{first} and {second} contact shapes are alike"
        difference = np.abs(readings[first].image.astype(float) - readings[second].image).mean()
        assert difference > 5.0, f"{first} and {second} images differ by {difference:.1f} levels only"


def test_facets_of_a_curved_surface_feel_smooth(sensor: TactileSensor) -> None:
    """A 24-sided cylinder feels like the cylinder it stands for, not like its flat facets."""
    radius = 0.03
    cylinder = trimesh.creation.cylinder(radius=radius, height=0.08, sections=24)
    vertex = cylinder.vertices[np.argmax(cylinder.vertices[:, 0])]
    point = np.array([vertex[0], vertex[1], 0.0])  # on an edge between two facets, at mid-height
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = sensor_rotation(np.array([-1.0, 0.0, 0.0])), point
    heights = sensor.height_map(cylinder, pose, 5.0)
    x, _ = pixel_grid(sensor.config.gel)
    across = x[80]  # image x is the object's y here
    near = np.abs(across) < 0.005
    true_x = np.sqrt(radius**2 - (point[1] + across[near]) ** 2)
    error = np.abs(point[0] + heights[80, near] - true_x)
    facet_sagitta = radius * (1 - np.cos(np.pi / 24))
    assert error.max() < 0.3 * facet_sagitta
    bends = np.diff(heights[80, near], 2)
    assert np.all(bends < 0)  # curving away everywhere: no flat facets, no kinks


def test_a_cup_rim_is_a_thin_curved_band(sensor: TactileSensor) -> None:
    """Pressing down on a 3 mm wall of radius 36.5 mm: a band as thin as the wall, bent like it."""
    cup = trimesh.creation.annulus(r_min=0.035, r_max=0.038, height=0.08)
    reading = sensor.probe(cup, GLAZE, np.array([0.0365, 0.0, 0.04]), np.array([0.0, 0.0, -1.0]), 5.0, 0)
    pixel_w, pixel_h = sensor.config.gel.pixel_size_m
    touched_rows = np.flatnonzero(reading.contact_mask.any(axis=1))
    widths_m = reading.contact_mask[touched_rows].sum(axis=1) * pixel_w
    centres = np.array([np.flatnonzero(reading.contact_mask[row]).mean() for row in touched_rows])
    assert len(touched_rows) * pixel_h > 0.02  # the band crosses most of the gel's length
    assert np.all(widths_m <= 0.003 + 2 * pixel_w)
    end, middle = 0.5 * (centres[0] + centres[-1]), centres[len(centres) // 2]
    half_chord_m = 0.5 * len(touched_rows) * pixel_h
    sagitta_m = half_chord_m**2 / (2 * 0.0365)
    # Bent like the wall; a little less, since the dome presses hardest near the gel's centre line.
    assert 0.5 * sagitta_m < abs(end - middle) * pixel_w < 1.2 * sagitta_m


def test_no_contact_away_from_the_surface(sensor: TactileSensor) -> None:
    rest = sensor.background
    hovering = sensor.probe(BOX, GLAZE, np.array([0.0, 0.0, 0.04]), np.array([0.0, 0.0, -1.0]), 5.0, 0)
    beside = sensor.probe(BOX, GLAZE, np.array([0.0, 0.09, 0.0]), np.array([0.0, 0.0, -1.0]), 5.0, 0)
    away = sensor.probe(BOX, GLAZE, np.array([0.0, 0.0, 0.03]), np.array([0.0, 0.0, 1.0]), 5.0, 0)
    for reading in (hovering, beside, away):
        assert not reading.contact and reading.press_depth_m == 0.0 and reading.contact_area_m2 == 0.0
        assert np.abs(reading.image.astype(float) - rest).mean() < 7.0  # the sensor at rest, plus noise


def test_material_in_the_way_is_felt_first(sensor: TactileSensor) -> None:
    """Probing a floor beside a wall: the gel meets the wall's top and never reaches the point."""
    floor = trimesh.creation.box((0.04, 0.04, 0.01))  # top at z = 0.005
    wall = trimesh.creation.box((0.04, 0.01, 0.01), transform=trimesh.transformations.translation_matrix(
        [0.0, 0.012, 0.01]))  # 5 mm high, from y = 7 mm to y = 17 mm
    reading = sensor.probe(floor.union(wall), GLAZE, np.array([0.0, 0.0, 0.005]), np.array([0.0, 0.0, -1.0]),
                           5.0, 0)
    rows, _ = np.nonzero(reading.contact_mask)
    # Looking down, image y is the object's -y: the wall's top shows above the image centre.
    assert reading.contact and rows.max() < 160 / 2 - 0.007 / 0.030 * 160 + 2


def high_frequency(sensor: TactileSensor, reading) -> float:
    contrast = reading.image.astype(np.float32) - sensor.background
    detail = contrast - cv2.GaussianBlur(contrast, (0, 0), 2.0)
    return float(detail[reading.contact_mask].std())


def test_wood_grain_and_glaze_feel_different(quiet_sensor: TactileSensor) -> None:
    grain = high_frequency(quiet_sensor, probe(quiet_sensor, "face", surface=GRAIN))
    glaze = high_frequency(quiet_sensor, probe(quiet_sensor, "face", surface=GLAZE))
    assert grain > 3.0 * glaze


def test_relief_is_fixed_to_the_object() -> None:
    """The same object point has the same relief whichever way the sensor looks at it."""
    waves = relief_waves(GRAIN)
    rng = np.random.default_rng(5)
    points = rng.uniform(-0.05, 0.05, (100, 3))
    origin_a, origin_b = np.array([0.01, 0.02, 0.03]), np.array([-0.04, 0.0, 0.02])
    heights_a = waves.height(origin_a, points - origin_a)
    heights_b = waves.height(origin_b, points - origin_b)
    np.testing.assert_allclose(heights_a, heights_b, atol=1e-3 * GRAIN.roughness_rms_m * 10)
    assert np.std(heights_a) == pytest.approx(GRAIN.roughness_rms_m, rel=0.5)


def test_same_seed_same_image_other_seed_other_noise(sensor: TactileSensor) -> None:
    first, again, other = (probe(sensor, "edge", surface=GRAIN, seed=seed) for seed in (7, 7, 8))
    assert first.image.tobytes() == again.image.tobytes()
    assert first.image.tobytes() != other.image.tobytes()
    noise = np.abs(first.image.astype(float) - other.image).mean()
    assert 3.0 < noise < 12.0  # two draws of std-7 noise, nothing else differs
    np.testing.assert_array_equal(first.contact_mask, other.contact_mask)


def test_a_fresh_sensor_gives_the_same_image() -> None:
    first = probe(TactileSensor(), "corner", surface=GRAIN, seed=3)
    second = probe(TactileSensor(), "corner", surface=GRAIN, seed=3)
    assert first.image.tobytes() == second.image.tobytes()


@pytest.mark.parametrize(("point", "direction", "force_n"), [
    ((np.nan, 0.0, 0.0), (0.0, 0.0, -1.0), 1.0),
    ((0.0, 0.0, 0.03), (0.0, 0.0, 0.0), 1.0),
    ((0.0, 0.0, 0.03), (0.0, 0.0, -1.0), 0.0),
])
def test_unchecked_input_is_refused(sensor: TactileSensor, point: tuple, direction: tuple,
                                    force_n: float) -> None:
    with pytest.raises(ValueError, match="finite point"):
        sensor.probe(BOX, GLAZE, np.array(point), np.array(direction), force_n, 0)


def test_probing_another_mesh_and_back_gives_the_same_image(sensor: TactileSensor) -> None:
    # The sensor keeps the smooth surface of the last mesh only: coming back builds it again.
    first = probe(sensor, "edge", surface=GRAIN, seed=2)
    built = sensor.smooth_surface(BOX)
    sensor.probe(trimesh.creation.icosphere(radius=0.05), GRAIN, np.array([0.0, 0.0, 0.05]),
                 np.array([0.0, 0.0, -1.0]), 5.0, 2)
    again = probe(sensor, "edge", surface=GRAIN, seed=2)
    assert sensor.smooth_surface(BOX) is not built  # the box's was let go for the sphere's
    assert first.image.tobytes() == again.image.tobytes()


def test_a_released_object_feels_the_same_and_holds_nothing_built(sensor: TactileSensor) -> None:
    obj = make_object("box", seed=5)
    point, direction = np.array(PLACES["face"][0]), np.array(PLACES["face"][1])
    touched = sensor.probe(obj.mesh, obj.surface, point, direction, 5.0, 1)
    released = obj.released()
    assert released.mesh is not obj.mesh and len(released.mesh._cache) == 0 < len(obj.mesh._cache)
    np.testing.assert_array_equal(released.mesh.vertices, obj.mesh.vertices)
    np.testing.assert_array_equal(released.mesh.faces, obj.mesh.faces)
    again = sensor.probe(released.mesh, released.surface, point, direction, 5.0, 1)
    assert touched.image.tobytes() == again.image.tobytes()
