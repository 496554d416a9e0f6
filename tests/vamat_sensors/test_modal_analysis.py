"""Physics of the voxel FEM modal analysis: element matrices, beam theory, material scaling, cache."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from vamat_sensors.core import hex_fem, modal_analysis
from vamat_sensors.core.modal_analysis import ModalCache, cache_key, compute_modes
from vamat_sensors.core.scene_object import PhysicalMaterial
from vamat_sensors.core.voxel_grid import ModalAnalysisError, choose_grid, voxelize

STEEL = PhysicalMaterial(density_kg_m3=7850.0, youngs_modulus_pa=2.0e11, poisson_ratio=0.29,
                         rayleigh_alpha=5.0, rayleigh_beta=3e-8)
#: Aluminium's E and rho with steel's Poisson ratio, so the frequency ratio is exactly sqrt(E rho).
LIGHT_ALLOY = PhysicalMaterial(density_kg_m3=2700.0, youngs_modulus_pa=7.0e10, poisson_ratio=0.29,
                               rayleigh_alpha=5.0, rayleigh_beta=3e-8)
#: A slender free-free bar (length 20 x side), where Euler-Bernoulli theory holds to about 1 %.
BAR_LENGTH_M, BAR_SIDE_M = 0.4, 0.02


def bar() -> trimesh.Trimesh:
    return trimesh.creation.box((BAR_LENGTH_M, BAR_SIDE_M, BAR_SIDE_M))


def euler_bernoulli_first_bending_hz(material: PhysicalMaterial) -> float:
    """f1 = (4.730^2 / (2 pi L^2)) sqrt(E I / (rho A)) of a free-free square bar."""
    radius_of_gyration_sq = BAR_SIDE_M**2 / 12.0
    return 4.730**2 / (2.0 * np.pi * BAR_LENGTH_M**2) * np.sqrt(
        material.youngs_modulus_pa * radius_of_gyration_sq / material.density_kg_m3)


def test_element_stiffness_is_symmetric_with_six_rigid_modes() -> None:
    ke = hex_fem.element_stiffness(0.01, 2.0e11, 0.29)
    assert np.allclose(ke, ke.T, rtol=0, atol=1e-6 * np.abs(ke).max())
    eigenvalues = np.linalg.eigvalsh(ke)
    assert np.sum(np.abs(eigenvalues) < 1e-8 * eigenvalues.max()) == 6
    assert eigenvalues.min() > -1e-8 * eigenvalues.max()


def test_element_stiffness_scales_with_pitch_and_modulus() -> None:
    base = hex_fem.element_stiffness(0.01, 1.0e9, 0.3)
    assert np.allclose(hex_fem.element_stiffness(0.02, 3.0e9, 0.3), 6.0 * base)


def test_element_mass_conserves_mass_per_direction() -> None:
    me = hex_fem.element_mass(0.01, 2000.0)
    translation = np.tile(np.eye(3), (8, 1))  # unit rigid translation along x, y, z
    assert np.allclose(translation.T @ me @ translation, 2000.0 * 0.01**3 * np.eye(3))


def test_nested_dissection_is_a_permutation() -> None:
    voxels = np.argwhere(np.ones((7, 5, 3), dtype=bool)).astype(np.int32)
    node_ijk, _ = hex_fem.element_nodes(voxels)
    order = hex_fem.nested_dissection(node_ijk, leaf_size=8)
    assert np.array_equal(np.sort(order), np.arange(len(node_ijk)))


def test_voxelize_fits_the_bar_exactly() -> None:
    grid = voxelize(bar(), 40)
    assert grid.pitch_m == pytest.approx(0.01)
    assert len(grid.voxel_ijk) == 40 * 2 * 2
    assert grid.origin_m == pytest.approx([-0.2, -0.01, -0.01])
    assert np.all(grid.solid_fraction == 1.0)


def test_voxelize_measures_partial_voxels() -> None:
    """At 30 voxels the 20 mm side spans 1.5 voxels of 13.3 mm: two voxels, each 3/4 solid."""
    grid = voxelize(bar(), 30)
    assert len(grid.voxel_ijk) == 30 * 2 * 2
    assert grid.solid_fraction == pytest.approx(np.full(120, 0.75**2))


def test_thin_walls_stay_connected() -> None:
    """A 3 mm wall in 6 mm voxels: every column keeps a (partial) voxel, so one solid remains."""
    plate = trimesh.creation.box((0.12, 0.12, 0.003))
    grid = voxelize(plate, 20)
    assert len(grid.voxel_ijk) >= 20 * 20
    volume = grid.solid_fraction.sum() * grid.pitch_m**3
    assert volume == pytest.approx(plate.volume, rel=0.05)


def test_bar_bending_frequency_converges_to_euler_bernoulli() -> None:
    """Errors measured: res 20 +22.9 %, 40 +5.6 %, 60 +2.1 %, 80 +0.8 % (1 to 4 voxels across)."""
    theory = euler_bernoulli_first_bending_hz(STEEL)
    errors = []
    for resolution in (20, 40, 60, 80):
        model = compute_modes(bar(), STEEL, resolution, n_modes=4)
        # The two lowest modes are the degenerate bending pair (y and z); both must agree.
        assert model.frequencies_hz[1] == pytest.approx(model.frequencies_hz[0], rel=1e-6)
        errors.append(abs(model.frequencies_hz[0] / theory - 1.0))
    assert all(fine < coarse for coarse, fine in zip(errors, errors[1:], strict=False)), errors
    assert errors[-1] < 0.10, errors
    assert errors[-1] < 0.02, errors  # what the finest grid actually reaches


def test_thin_free_plate_matches_kirchhoff_theory() -> None:
    """A 4 mm steel disc of radius 0.1 m, thinner than its voxels: (2, 0) mode within 10 %.

    Kirchhoff: f = 5.253 / (2 pi a^2) sqrt(D / (rho h)), D = E h^3 / (12 (1 - nu^2)), for a free
    plate with nu = 0.3 (Leissa). The grid is refined to about 4 mm voxels; 24 asked: +6 %.
    """
    steel = replace(STEEL, poisson_ratio=0.3)
    radius, thickness = 0.1, 0.004
    rigidity = steel.youngs_modulus_pa * thickness**3 / (12.0 * (1.0 - 0.3**2))
    theory = 5.253 / (2.0 * np.pi * radius**2) * np.sqrt(rigidity / (steel.density_kg_m3 * thickness))
    disc = trimesh.creation.cylinder(radius=radius, height=thickness, sections=96)
    model = compute_modes(disc, steel, 24, n_modes=3, max_dofs=12000)
    assert model.frequencies_hz[0] == pytest.approx(theory, rel=0.10)


def test_solid_ball_has_no_spurious_surface_modes() -> None:
    """A 0.2 m steel ball: the lowest modes are Lamb's five-fold torsional n = 2 mode.

    Theory: omega a / c_s = 2.501. Voxels cut by the sphere hold slivers; under a bare cube law
    they would ring at a few kHz on their own (and take minutes to solve). Measured at 12 voxels:
    -10 % (the partial surface voxels are softened).
    """
    steel = replace(STEEL, rayleigh_alpha=0.0, rayleigh_beta=0.0)
    radius = 0.1
    shear_speed = np.sqrt(steel.youngs_modulus_pa / (2.0 * (1.0 + steel.poisson_ratio)) / steel.density_kg_m3)
    theory = 2.501 * shear_speed / (2.0 * np.pi * radius)
    model = compute_modes(trimesh.creation.icosphere(subdivisions=3, radius=radius), steel, 12, n_modes=6,
                          band_hz=(20.0, 40000.0))
    assert model.frequencies_hz[:5] == pytest.approx(np.full(5, model.frequencies_hz[0]), rel=1e-3)
    assert model.frequencies_hz[0] == pytest.approx(theory, rel=0.12)


def test_stiffness_follows_the_cube_law_above_the_floor() -> None:
    phi = np.array([1.0, 0.5, 0.25, 0.1])
    expected = [1.0, 0.125, 0.25**3, 0.1 * modal_analysis.CUBE_LAW_FLOOR**2]
    assert modal_analysis.stiffness_scale(phi) == pytest.approx(expected)


def test_modes_do_not_depend_on_earlier_solves() -> None:
    # The square bar has pairs of equal-frequency bending modes; their basis must not vary with
    # what ARPACK solved before in the same process.
    first = compute_modes(bar(), STEEL, 20, n_modes=8)
    compute_modes(trimesh.creation.box((0.1, 0.05, 0.02)), STEEL, 12, n_modes=4)
    again = compute_modes(bar(), STEEL, 20, n_modes=8)
    np.testing.assert_array_equal(again.frequencies_hz, first.frequencies_hz)
    np.testing.assert_array_equal(again.mode_shapes, first.mode_shapes)


def test_frequency_ratio_of_two_materials_follows_sqrt_e_over_rho() -> None:
    steel = compute_modes(bar(), STEEL, 40, n_modes=10)
    alloy = compute_modes(bar(), LIGHT_ALLOY, 40, n_modes=10)
    expected = np.sqrt(STEEL.youngs_modulus_pa * LIGHT_ALLOY.density_kg_m3
                       / (LIGHT_ALLOY.youngs_modulus_pa * STEEL.density_kg_m3))
    ratios = steel.frequencies_hz[:8] / alloy.frequencies_hz[:8]
    assert ratios == pytest.approx(np.full(8, expected), rel=0.01)


def test_damping_per_mode_follows_rayleigh_alpha_and_beta() -> None:
    damped = replace(STEEL, rayleigh_alpha=40.0, rayleigh_beta=2e-6)
    model = compute_modes(bar(), damped, 40, n_modes=12)
    slope, intercept = np.polyfit(model.eigenvalues, model.damping_1_s, 1)
    assert slope == pytest.approx(damped.rayleigh_beta / 2.0, rel=1e-6)
    assert intercept == pytest.approx(damped.rayleigh_alpha / 2.0, rel=1e-4)
    # Damped frequencies: omega_d^2 = lambda - d^2.
    omega = 2.0 * np.pi * model.frequencies_hz
    assert omega**2 + model.damping_1_s**2 == pytest.approx(model.eigenvalues, rel=1e-9)


def test_modes_are_mass_normalised_and_rigid_modes_dropped() -> None:
    model = compute_modes(bar(), STEEL, 30, n_modes=6)
    assert model.n_modes == 6
    assert model.frequencies_hz.min() > 20.0
    assert np.all(np.diff(model.eigenvalues) >= 0)
    mass = hex_fem.assemble(model.voxel_nodes, len(model.node_ijk),
                            hex_fem.element_mass(model.grid.pitch_m, STEEL.density_kg_m3),
                            model.grid.solid_fraction)
    shapes = model.mode_shapes.reshape(-1, model.n_modes).astype(np.float64)
    assert shapes.T @ (mass @ shapes) == pytest.approx(np.eye(model.n_modes), abs=1e-4)


def test_cache_returns_identical_modes(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    cache = ModalCache(tmp_path)
    first = cache.modes(bar(), STEEL, 20, n_modes=6)
    assert len(list(tmp_path.glob("*.npz"))) == 1

    def fail(*args, **kwargs):
        raise AssertionError("the cache should have answered")

    monkeypatch.setattr(modal_analysis, "compute_modes", fail)
    second = cache.modes(bar(), STEEL, 20, n_modes=6)
    for name in ("eigenvalues", "damping_1_s", "frequencies_hz", "mode_shapes", "node_ijk", "voxel_nodes"):
        assert np.array_equal(getattr(first, name), getattr(second, name)), name
    assert np.array_equal(first.grid.voxel_ijk, second.grid.voxel_ijk)
    assert (second.grid.pitch_m, second.grid.resolution) == (first.grid.pitch_m, first.grid.resolution)


def test_cache_key_depends_on_mesh_material_and_resolution() -> None:
    keys = {cache_key(bar(), STEEL, 20, 6), cache_key(bar(), LIGHT_ALLOY, 20, 6),
            cache_key(bar(), STEEL, 24, 6), cache_key(trimesh.creation.box((0.4, 0.02, 0.03)), STEEL, 20, 6)}
    assert len(keys) == 4
    assert cache_key(bar(), STEEL, 20, 6) == cache_key(bar(), STEEL, 20, 6)


def test_thin_objects_get_a_finer_grid_and_bulky_ones_a_coarser() -> None:
    """A 1.5 mm blade is missed by 7.5 mm voxels; a solid cube at 24 voxels has 47k DOFs."""
    blade = trimesh.creation.box((0.18, 0.02, 0.0015))
    with pytest.raises(ModalAnalysisError):
        voxelize(blade, 24)
    grid = choose_grid(blade, 24)
    assert grid.resolution > 24
    assert grid.solid_fraction.sum() * grid.pitch_m**3 == pytest.approx(blade.volume, rel=0.15)
    cube = choose_grid(trimesh.creation.box((0.05, 0.05, 0.05)), 24, max_dofs=6000)
    assert cube.resolution < 24
    assert 3 * len(hex_fem.element_nodes(cube.voxel_ijk)[0]) <= 6000


def test_voxelize_rejects_open_meshes() -> None:
    mesh = bar()
    open_mesh = trimesh.Trimesh(mesh.vertices, mesh.faces[:-2], process=False)
    with pytest.raises(ModalAnalysisError, match="watertight"):
        voxelize(open_mesh, 20)
