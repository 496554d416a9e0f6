"""The material model: the documented table, per-object spreads, overlapping looks, textures."""

import numpy as np
import pytest

from vamat_sensors.core.materials import (
    LOOKS,
    NOMINAL_PHYSICS,
    SURFACE_FINISHES,
    draw_appearance,
    draw_material_model,
    draw_physical,
    draw_surface,
)
from vamat_sensors.core.scene_object import MATERIALS
from vamat_sensors.core.textures import TEXTURES, make_texture

#: reference/simulation.md (NeuralSound / KleinPAT Table 4): rho, E, nu, alpha, beta.
REFERENCE = {
    "ceramic": (2700, 7.2e10, 0.19, 6, 1e-7),
    "wood": (750, 1.1e10, 0.25, 60, 2e-6),
    "plastic": (1070, 1.4e9, 0.35, 30, 1e-6),
    "iron": (8000, 2.1e11, 0.28, 5, 1e-7),
    "polycarbonate": (1190, 2.4e9, 0.37, 0.5, 4e-7),
    "steel": (7850, 2.0e11, 0.29, 5, 3e-8),
}


def draws(material: str, n: int = 200, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.array([list(vars(draw_physical(material, rng)).values()) for _ in range(n)])


def test_the_table_is_the_reference_table() -> None:
    assert set(NOMINAL_PHYSICS) == set(MATERIALS) == set(LOOKS)
    for material, values in REFERENCE.items():
        assert tuple(vars(NOMINAL_PHYSICS[material]).values()) == pytest.approx(values)


@pytest.mark.parametrize("material", MATERIALS)
def test_objects_vary_a_little_around_the_nominal_values(material: str) -> None:
    values = draws(material)
    nominal = np.array(REFERENCE[material], dtype=float)
    assert np.all(values > 0)
    assert np.all(np.abs(values / nominal - 1) < 0.75)  # damping spreads most, still bounded
    np.testing.assert_allclose(np.median(values, axis=0), nominal, rtol=0.05)
    assert np.all(values.std(axis=0) > 0)  # every parameter varies between objects


@pytest.mark.parametrize(("a", "b"), [("iron", "steel"), ("plastic", "polycarbonate")])
def test_confusable_materials_stay_close(a: str, b: str) -> None:
    density_a, density_b = draws(a)[:, 0], draws(b, seed=1)[:, 0]
    assert abs(np.median(density_a) / np.median(density_b) - 1) < 0.15
    overlap = (density_a.max() > density_b.min()) and (density_b.max() > density_a.min())
    assert overlap, "densities of confusable materials should overlap between objects"


def test_draws_are_seeded() -> None:
    first = draw_material_model("wood", (3, 4))
    second = draw_material_model("wood", (3, 4))
    assert first[0] == second[0] and first[2] == second[2]
    assert np.array_equal(first[1].texture_rgb, second[1].texture_rgb)
    assert first[1].base_color_rgb == second[1].base_color_rgb
    assert draw_material_model("wood", (3, 5))[0] != first[0]


@pytest.mark.parametrize("material", MATERIALS)
def test_looks_are_valid(material: str) -> None:
    for look in LOOKS[material]:
        assert look.texture_kind in TEXTURES and look.finish in SURFACE_FINISHES
        assert all(0 <= lo <= hi <= 1 for lo, hi in zip(look.hsv_low, look.hsv_high, strict=True))
        appearance = draw_appearance(look, np.random.default_rng(0), texture_size=32)
        assert all(0 <= c <= 1 for c in appearance.base_color_rgb)
        assert 0 <= appearance.specular_coeff <= 1 and appearance.texture_rgb.shape == (32, 32, 3)


def test_appearances_overlap_between_materials() -> None:
    kinds = {m: {look.texture_kind for look in LOOKS[m]} for m in MATERIALS}
    assert "brushed_metal" in kinds["steel"] & kinds["iron"]
    assert sum("painted" in kinds[m] for m in MATERIALS) >= 5
    assert "clear" in kinds["plastic"] & kinds["polycarbonate"]


@pytest.mark.parametrize("finish", sorted(SURFACE_FINISHES))
def test_surfaces_are_drawn_within_their_finish(finish: str) -> None:
    ranges = SURFACE_FINISHES[finish]
    surface = draw_surface(finish, np.random.default_rng(2))
    assert surface.kind == finish
    assert ranges.roughness_rms_m[0] <= surface.roughness_rms_m <= ranges.roughness_rms_m[1]
    assert ranges.wavelength_m[0] <= surface.wavelength_m <= ranges.wavelength_m[1]
    assert ranges.anisotropy[0] <= surface.anisotropy <= ranges.anisotropy[1]


def test_touch_can_tell_rough_from_smooth_finishes() -> None:
    assert SURFACE_FINISHES["cast"].roughness_rms_m[0] > 10 * SURFACE_FINISHES["glaze"].roughness_rms_m[1]
    assert SURFACE_FINISHES["grain"].anisotropy[0] > SURFACE_FINISHES["cast"].anisotropy[1]


@pytest.mark.parametrize("kind", sorted(TEXTURES))
def test_textures_are_seeded_tileable_images(kind: str) -> None:
    image = make_texture(kind, np.random.default_rng(5), 64)
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    assert np.array_equal(image, make_texture(kind, np.random.default_rng(5), 64))
    luminance = image[:, :, 0].astype(float)
    inner = np.abs(np.diff(luminance, axis=0)).mean() + np.abs(np.diff(luminance, axis=1)).mean()
    seam = np.abs(luminance[0] - luminance[-1]).mean() + np.abs(luminance[:, 0] - luminance[:, -1]).mean()
    assert seam <= 2.5 * inner + 1.0  # the wrap-around seam is no sharper than the texture itself


def test_unknown_names_fail_clearly() -> None:
    with pytest.raises(KeyError, match="known"):
        make_texture("marble", np.random.default_rng(0))
    with pytest.raises(KeyError, match="known"):
        draw_physical("glass", np.random.default_rng(0))
