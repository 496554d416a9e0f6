"""The simulated world's description of one object: geometry, material physics, appearance.

Every simulator node (camera, tactile, impact audio) loads the same object set and looks an
object up by id when ``scene/object`` announces it; what downstream nodes see of it is only what
``ObjectInfo`` carries (id, name, category, mesh), never the material.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import trimesh

#: The study's material labels, in the order every classifier uses.
MATERIALS: tuple[str, ...] = ("ceramic", "iron", "plastic", "polycarbonate", "steel", "wood")


@dataclass(frozen=True)
class PhysicalMaterial:
    """Isotropic linear-elastic material with Rayleigh damping (SI units)."""

    density_kg_m3: float
    youngs_modulus_pa: float
    poisson_ratio: float
    rayleigh_alpha: float  # mass-proportional damping, 1/s
    rayleigh_beta: float  # stiffness-proportional damping, s


@dataclass(frozen=True)
class Appearance:
    """How the object looks to PyBullet's TinyRenderer."""

    base_color_rgb: tuple[float, float, float]  # multiplies the texture, each in [0, 1]
    texture_rgb: np.ndarray = field(repr=False, compare=False)  # HxWx3 uint8 tileable texture
    texture_kind: str  # e.g. "wood_grain", "glaze_speckle", "brushed_metal", "painted"
    ambient_coeff: float  # TinyRenderer lightAmbientCoeff
    diffuse_coeff: float  # TinyRenderer lightDiffuseCoeff
    specular_coeff: float  # TinyRenderer lightSpecularCoeff (glossiness)


@dataclass(frozen=True)
class SurfaceTexture:
    """Micro-texture of the surface as a touch sensor feels it (heights in metres)."""

    kind: str  # e.g. "grain", "glaze", "brushed", "cast", "smooth"
    roughness_rms_m: float  # RMS height of the micro-relief
    wavelength_m: float  # dominant spatial period of the relief
    anisotropy: float  # 0 isotropic .. 1 fully directional (grain, brushing)
    seed: int  # seeds the relief pattern, so the same object always feels the same


@dataclass(frozen=True)
class SceneObject:
    """One object of an object set, metric, in its own frame: z up, bounding-box centre at the origin."""

    object_id: str
    name: str
    category: str
    material: str  # one of MATERIALS; ground truth, never sent to classifiers
    mesh: trimesh.Trimesh = field(repr=False, compare=False)  # watertight, metres
    physical: PhysicalMaterial
    appearance: Appearance
    surface: SurfaceTexture
    repairs: tuple[str, ...] = ()  # what was repaired in an external mesh to make it watertight

    def released(self) -> SceneObject:
        """This object with a copy of its mesh that has none of what queries built on the mesh
        (ray-casting and proximity structures, adjacency): the original's memory is freed once
        nothing holds it, so a node keeps that only for the object in the cell."""
        return replace(self, mesh=self.mesh.copy(include_cache=False))

    @property
    def bounding_radius_m(self) -> float:
        """Radius of the smallest origin-centred sphere that holds the mesh."""
        return float(np.linalg.norm(self.mesh.vertices, axis=1).max())
