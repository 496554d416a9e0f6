"""The material model of the simulated world: physics, appearance and surface micro-texture.

Every number the world uses for a material is in the tables of this module, with its source:

* :data:`NOMINAL_PHYSICS`: density, Young's modulus, Poisson ratio and Rayleigh damping, the
  table of NeuralSound / PyModalSound (identical to KleinPAT, Wang & James 2019, Table 4, and
  used by RealImpact), which covers exactly ObjectFolder's material labels.
* :data:`PHYSICS_SPREAD`: how much one object differs from the nominal values (real objects
  of one material differ by alloy, grade, moisture, glaze). vamat's choice: small enough that
  iron/steel and plastic/polycarbonate stay as close as the paper's confusion matrices suggest.
* :data:`LOOKS`: overlapping per-material appearance distributions (colour in HSV, texture
  kind, TinyRenderer's ambient/diffuse/specular coefficients) and the surface finish each look
  has. Real plastic and ceramic come in any colour, steel and iron are both grey metal, wood
  and cast iron can be painted or enamelled: vision has to earn its accuracy.
* :data:`SURFACE_FINISHES`: micro-relief of each finish for touch, RMS heights from typical
  surface-finish charts (Ra of machining and forming processes, ISO 1302 / ASME B46.1 tables;
  SPI and VDI 3400 mould finishes for plastics; EN 10088-2 / ASTM A480 finishes for stainless
  steel; RMS ~ 1.1-1.25 Ra), wavelengths from the scale of the features (wood pores and
  growth lines 0.5-2 mm, the lay of a 120-180 grit brushing 50-300 um, sand grains 0.2-1 mm).
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import numpy as np

from vamat_sensors.core.scene_object import MATERIALS, Appearance, PhysicalMaterial, SurfaceTexture
from vamat_sensors.core.textures import make_texture

#: Nominal physics per material (SI units): NeuralSound / KleinPAT Table 4.
NOMINAL_PHYSICS: dict[str, PhysicalMaterial] = {
    "ceramic": PhysicalMaterial(2700.0, 7.2e10, 0.19, 6.0, 1e-7),
    "iron": PhysicalMaterial(8000.0, 2.1e11, 0.28, 5.0, 1e-7),
    "plastic": PhysicalMaterial(1070.0, 1.4e9, 0.35, 30.0, 1e-6),
    "polycarbonate": PhysicalMaterial(1190.0, 2.4e9, 0.37, 0.5, 4e-7),
    "steel": PhysicalMaterial(7850.0, 2.0e11, 0.29, 5.0, 3e-8),
    "wood": PhysicalMaterial(750.0, 1.1e10, 0.25, 60.0, 2e-6),
}

#: Per-object spread around the nominal values (vamat's choice): log-normal sigma for the
#: positive quantities, an absolute normal sigma for the Poisson ratio.
PHYSICS_SPREAD: dict[str, float] = {
    "density_kg_m3": 0.03,
    "youngs_modulus_pa": 0.08,
    "poisson_ratio": 0.01,
    "rayleigh_alpha": 0.15,
    "rayleigh_beta": 0.15,
}


@dataclass(frozen=True)
class SurfaceFinish:
    """Ranges of the micro-relief of one surface finish (metres)."""

    roughness_rms_m: tuple[float, float]
    wavelength_m: tuple[float, float]
    anisotropy: tuple[float, float]


#: Surface finishes a touch sensor can feel (sources in the module docstring).
SURFACE_FINISHES: dict[str, SurfaceFinish] = {
    "grain": SurfaceFinish((4e-6, 20e-6), (0.5e-3, 2e-3), (0.7, 0.95)),  # sanded wood, Ra 3-16 um
    "painted": SurfaceFinish((1e-6, 4e-6), (0.5e-3, 2e-3), (0.3, 0.6)),  # paint over grain
    "glaze": SurfaceFinish((2e-8, 1e-7), (0.1e-3, 0.5e-3), (0.0, 0.1)),  # fired glaze, Ra < 0.1 um
    "bisque": SurfaceFinish((1e-6, 5e-6), (0.05e-3, 0.3e-3), (0.0, 0.1)),  # unglazed clay
    "brushed": SurfaceFinish((2e-7, 1e-6), (50e-6, 300e-6), (0.85, 0.98)),  # No. 4, 120-180 grit lay
    "polished": SurfaceFinish((2e-8, 1e-7), (50e-6, 200e-6), (0.0, 0.2)),  # No. 8 mirror
    "cast": SurfaceFinish((6e-6, 25e-6), (0.2e-3, 1e-3), (0.0, 0.15)),  # sand casting, Ra 6-25 um
    "enamel": SurfaceFinish((5e-8, 3e-7), (0.1e-3, 0.5e-3), (0.0, 0.1)),  # vitreous enamel
    "textured": SurfaceFinish((1e-6, 8e-6), (0.1e-3, 0.5e-3), (0.0, 0.2)),  # VDI 3400 / SPI D
    "smooth": SurfaceFinish((2e-8, 2e-7), (0.1e-3, 0.5e-3), (0.0, 0.1)),  # SPI A/B polished mould
}


@dataclass(frozen=True)
class Look:
    """One way a material appears: colour box (HSV), texture, light response and surface finish."""

    weight: float  # relative probability among the material's looks
    texture_kind: str  # key of textures.TEXTURES
    hsv_low: tuple[float, float, float]
    hsv_high: tuple[float, float, float]
    ambient: tuple[float, float]  # TinyRenderer lightAmbientCoeff range
    diffuse: tuple[float, float]  # lightDiffuseCoeff range
    specular: tuple[float, float]  # lightSpecularCoeff range: 0 matte .. 1 mirror-like gloss
    finish: str  # key of SURFACE_FINISHES


#: Stream numbers appended to an object's seed entropy (the shape uses stream 0).
PHYSICS_STREAM, LOOK_STREAM, SURFACE_STREAM = 1, 2, 3

ANY_HUE = ((0.0, 0.35, 0.35), (1.0, 0.9, 0.95))  # saturated colours of paints, glazes, pigments
GREY_METAL = ((0.55, 0.0, 0.45), (0.65, 0.08, 0.85))

#: Appearance distributions per material; they overlap on purpose (module docstring).
LOOKS: dict[str, tuple[Look, ...]] = {
    "ceramic": (
        Look(0.35, "glaze_speckle", (0.05, 0.0, 0.82), (0.15, 0.15, 1.0), (0.45, 0.65), (0.5, 0.7),
             (0.4, 0.9), "glaze"),
        Look(0.4, "painted", *ANY_HUE, (0.45, 0.65), (0.5, 0.7), (0.4, 0.9), "glaze"),
        Look(0.25, "matte", (0.02, 0.35, 0.45), (0.1, 0.7, 0.8), (0.5, 0.7), (0.5, 0.7),
             (0.0, 0.15), "bisque"),
    ),
    "plastic": (
        Look(0.45, "matte", *ANY_HUE, (0.45, 0.65), (0.5, 0.7), (0.05, 0.3), "textured"),
        Look(0.4, "painted", *ANY_HUE, (0.45, 0.65), (0.5, 0.7), (0.3, 0.7), "smooth"),
        Look(0.15, "clear", (0.0, 0.1, 0.7), (1.0, 0.5, 1.0), (0.5, 0.7), (0.4, 0.6),
             (0.4, 0.8), "smooth"),
    ),
    "polycarbonate": (
        Look(0.4, "clear", (0.5, 0.0, 0.85), (0.65, 0.12, 1.0), (0.55, 0.75), (0.35, 0.55),
             (0.6, 1.0), "smooth"),
        Look(0.4, "clear", (0.0, 0.2, 0.6), (1.0, 0.6, 0.95), (0.5, 0.7), (0.4, 0.6),
             (0.5, 1.0), "smooth"),
        Look(0.2, "painted", *ANY_HUE, (0.45, 0.65), (0.5, 0.7), (0.3, 0.7), "smooth"),
    ),
    "steel": (
        Look(0.55, "brushed_metal", *GREY_METAL, (0.35, 0.55), (0.45, 0.65), (0.5, 0.9), "brushed"),
        Look(0.3, "painted", (0.55, 0.0, 0.6), (0.65, 0.05, 0.95), (0.3, 0.5), (0.45, 0.65),
             (0.8, 1.0), "polished"),
        Look(0.15, "painted", *ANY_HUE, (0.45, 0.65), (0.5, 0.7), (0.4, 0.8), "enamel"),
    ),
    "iron": (
        Look(0.6, "cast_metal", (0.55, 0.0, 0.15), (0.65, 0.1, 0.45), (0.4, 0.6), (0.5, 0.7),
             (0.05, 0.35), "cast"),
        Look(0.15, "brushed_metal", *GREY_METAL, (0.35, 0.55), (0.45, 0.65), (0.4, 0.8), "brushed"),
        Look(0.25, "painted", *ANY_HUE, (0.45, 0.65), (0.5, 0.7), (0.4, 0.9), "enamel"),
    ),
    "wood": (
        Look(0.75, "wood_grain", (0.05, 0.3, 0.3), (0.11, 0.65, 0.88), (0.45, 0.65), (0.5, 0.7),
             (0.02, 0.3), "grain"),
        Look(0.25, "painted", *ANY_HUE, (0.45, 0.65), (0.5, 0.7), (0.05, 0.45), "painted"),
    ),
}


def _check_material(material: str) -> None:
    if material not in MATERIALS:
        raise KeyError(f"unknown material {material!r}; known: {list(MATERIALS)}")


def draw_physical(material: str, rng: np.random.Generator) -> PhysicalMaterial:
    """Draw one object's physics around the material's nominal values."""
    _check_material(material)
    nominal = NOMINAL_PHYSICS[material]
    spread = PHYSICS_SPREAD

    def lognormal(value: float, key: str) -> float:
        return float(value * np.exp(rng.normal(0.0, spread[key])))

    return PhysicalMaterial(
        density_kg_m3=lognormal(nominal.density_kg_m3, "density_kg_m3"),
        youngs_modulus_pa=lognormal(nominal.youngs_modulus_pa, "youngs_modulus_pa"),
        poisson_ratio=float(np.clip(nominal.poisson_ratio + rng.normal(0.0, spread["poisson_ratio"]),
                                    0.05, 0.45)),
        rayleigh_alpha=lognormal(nominal.rayleigh_alpha, "rayleigh_alpha"),
        rayleigh_beta=lognormal(nominal.rayleigh_beta, "rayleigh_beta"),
    )


def draw_look(material: str, rng: np.random.Generator) -> Look:
    """Choose one of the material's looks by weight."""
    _check_material(material)
    looks = LOOKS[material]
    weights = np.array([look.weight for look in looks])
    return looks[int(rng.choice(len(looks), p=weights / weights.sum()))]


def draw_appearance(look: Look, rng: np.random.Generator, texture_size: int = 128) -> Appearance:
    """Draw a colour, light coefficients and a texture image from a look."""
    hsv = rng.uniform(look.hsv_low, look.hsv_high)
    rgb = tuple(float(c) for c in colorsys.hsv_to_rgb(*hsv))
    return Appearance(
        base_color_rgb=(rgb[0], rgb[1], rgb[2]),
        texture_rgb=make_texture(look.texture_kind, rng, texture_size),
        texture_kind=look.texture_kind,
        ambient_coeff=float(rng.uniform(*look.ambient)),
        diffuse_coeff=float(rng.uniform(*look.diffuse)),
        specular_coeff=float(rng.uniform(*look.specular)),
    )


def draw_surface(finish: str, rng: np.random.Generator) -> SurfaceTexture:
    """Draw a micro-texture from a surface finish; its seed fixes the relief pattern for good."""
    ranges = SURFACE_FINISHES[finish]
    return SurfaceTexture(
        kind=finish,
        roughness_rms_m=float(np.exp(rng.uniform(*np.log(ranges.roughness_rms_m)))),
        wavelength_m=float(np.exp(rng.uniform(*np.log(ranges.wavelength_m)))),
        anisotropy=float(rng.uniform(*ranges.anisotropy)),
        seed=int(rng.integers(0, 2**31 - 1)),
    )


def draw_material_model(material: str, entropy: tuple[int, ...],
                        texture_size: int = 128) -> tuple[PhysicalMaterial, Appearance, SurfaceTexture]:
    """Draw physics, appearance and surface of one object, each from its own stream of ``entropy``.

    Separate streams keep each part stable when the drawing of another one changes.
    """
    physics_rng, look_rng, surface_rng = (np.random.default_rng(np.random.SeedSequence([*entropy, stream]))
                                          for stream in (PHYSICS_STREAM, LOOK_STREAM, SURFACE_STREAM))
    physical = draw_physical(material, physics_rng)
    look = draw_look(material, look_rng)
    appearance = draw_appearance(look, look_rng, texture_size)
    surface = draw_surface(look.finish, surface_rng)
    return physical, appearance, surface
