"""The DIGIT-like gel: its geometry, how deep a force presses it, and how the elastomer deforms.

Heights are measured along the sensor's optical axis *towards the sensor* (the negative
approach direction), in metres, on the sensor's pixel grid: row ``r`` and column ``c`` sample
the point ``x = (c + 0.5 - W / 2) * pixel_width``, ``y = (r + 0.5 - H / 2) * pixel_height`` of
the gel plane (optical frame: x right, y down, z into the object).

Mechanics. The gel is a dome (a sphere cap of radius ``dome_radius_m``, at most
``dome_max_m`` high, as TACTO's DIGIT gel) on a bed of independent springs (a Winkler
foundation: pressure = E / thickness x indentation). It is lowered along the optical axis until
it first touches the surface, then pushed further by the press depth at which the spring forces
add up to the requested force. On a flat face this gives F = pi R k depth^2 (contact area
growing linearly with depth); on an edge or a corner the same force presses deeper over a
smaller area, which is what makes them look different. The depth is capped at
``max_press_depth_m`` (TACTO's 5 mm): beyond that the sensor bottoms out and the reading
reports the force it actually applied.

The elastomer cannot follow steps sharper than its own thickness: around the contact it forms a
smooth skirt (a Gaussian of ``smoothing_sigma_m`` of the indentation, never below it, since the
gel must not pass through the object). The press reports the bed's pressure, with which
``gel_relief`` decides how much micro-relief the gel takes on. The reflective coating (a
pigmented skin of some micrometres) is thinner than a pixel and follows the gel's surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class GelConfig:
    """Geometry and mechanics of the gel (SI units)."""

    width_px: int = 120  # image columns across the gel (TACTO's DIGIT renders 120 x 160)
    height_px: int = 160  # image rows along the gel
    width_m: float = 0.020  # gel extent along image x (TACTO's DIGIT gel: 20 mm x 30 mm)
    height_m: float = 0.030  # gel extent along image y
    dome_radius_m: float = 0.1  # curvature radius of the gel's dome
    dome_max_m: float = 0.005  # the dome's height is clipped here
    stiffness_pa: float = 3.0e5  # Young's modulus of the silicone elastomer
    thickness_m: float = 0.002  # elastomer thickness (spring length of the Winkler bed)
    max_press_depth_m: float = 0.005  # deepest press the sensor allows
    smoothing_sigma_m: float = 2.5e-4  # width of the elastomer's skirt around a contact

    def validate(self) -> GelConfig:
        """Return self, or raise ValueError naming the first invalid field."""
        if self.width_px < 8 or self.height_px < 8:
            raise ValueError(f"gel image must be at least 8 x 8 px, got {self.width_px} x {self.height_px}")
        positive = {
            "width_m": self.width_m, "height_m": self.height_m, "dome_radius_m": self.dome_radius_m,
            "stiffness_pa": self.stiffness_pa, "thickness_m": self.thickness_m,
            "max_press_depth_m": self.max_press_depth_m, "smoothing_sigma_m": self.smoothing_sigma_m,
        }
        for name, value in positive.items():
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"gel {name} must be positive, got {value}")
        if not self.dome_max_m >= 0:
            raise ValueError(f"gel dome_max_m must not be negative, got {self.dome_max_m}")
        return self

    @property
    def pixel_size_m(self) -> tuple[float, float]:
        """Return (pixel width, pixel height) on the gel, metres."""
        return self.width_m / self.width_px, self.height_m / self.height_px

    @property
    def spring_rate_pa_per_m(self) -> float:
        """Pressure per metre of indentation of the Winkler bed."""
        return self.stiffness_pa / self.thickness_m


@dataclass(frozen=True)
class GelPress:
    """The gel pressed onto a height map."""

    deformation_m: np.ndarray  # HxW float32, how far the gel surface is pushed towards the camera
    contact_mask: np.ndarray  # HxW bool, where the gel touches the object
    pressure_pa: np.ndarray  # HxW float32, the bed's contact pressure (0 where it does not touch)
    press_depth_m: float  # depth beyond the first touch
    force_n: float  # force the springs carry (the requested one unless the gel bottomed out)

    @property
    def contact(self) -> bool:
        return bool(self.contact_mask.any())


def pixel_grid(config: GelConfig) -> tuple[np.ndarray, np.ndarray]:
    """Return HxW arrays (x, y) of the pixel centres on the gel plane, metres."""
    pixel_w, pixel_h = config.pixel_size_m
    xs = (np.arange(config.width_px) + 0.5 - config.width_px / 2) * pixel_w
    ys = (np.arange(config.height_px) + 0.5 - config.height_px / 2) * pixel_h
    return np.meshgrid(xs, ys)


def dome_offset(config: GelConfig) -> np.ndarray:
    """Return HxW: how far the undeformed gel surface lies behind its apex, metres."""
    x, y = pixel_grid(config)
    return np.minimum((x**2 + y**2) / (2.0 * config.dome_radius_m), config.dome_max_m)


def first_touch_gap(height_m: np.ndarray, dome_m: np.ndarray) -> np.ndarray:
    """Return HxW: how far each pixel is from touching when the gel first meets the surface.

    ``height_m`` is -inf where no surface lies under a pixel. The result is <= 0 with a maximum
    of 0 at the first touch, or all -inf when nothing is under the gel.
    """
    clearance = height_m - dome_m
    top = np.max(clearance)
    if not np.isfinite(top):
        return np.full(height_m.shape, -np.inf)
    return clearance - top


def press_depth_for_force(gap_m: np.ndarray, force_n: float, config: GelConfig) -> float:
    """Solve the Winkler bed exactly for the press depth that carries ``force_n``.

    F(depth) = k A sum(max(gap + depth, 0)) is piecewise linear in depth; the pieces start at
    the sorted gaps, so the root is found in one sort and one cumulative sum.
    """
    pixel_w, pixel_h = config.pixel_size_m
    unit = config.spring_rate_pa_per_m * pixel_w * pixel_h  # newtons per metre per pixel
    gaps = np.sort(-gap_m[np.isfinite(gap_m)].ravel())  # ascending, gaps[0] == 0
    if gaps.size == 0:
        return 0.0
    target = force_n / unit  # sum of indentations needed, metres
    below = np.concatenate(([0.0], np.cumsum(gaps)[:-1]))  # sum of the gaps before each one
    load_at = np.arange(gaps.size) * gaps - below  # required sum when the depth equals gaps[j]
    active = int(np.searchsorted(load_at, target, side="right"))  # pixels touching at the root
    depth = (target + below[active - 1] + gaps[active - 1]) / active
    return float(min(depth, config.max_press_depth_m))


def press(height_m: np.ndarray, force_n: float, config: GelConfig,
          dome_m: np.ndarray | None = None) -> GelPress:
    """Press the gel onto a height map with a force, and deform the elastomer.

    ``height_m`` is HxW on the sensor grid (-inf where no surface is under a pixel), relative to
    any plane normal to the optical axis. Returns no contact when nothing is under the gel.
    """
    dome = dome_offset(config) if dome_m is None else dome_m
    gap = first_touch_gap(height_m, dome)
    shape = (config.height_px, config.width_px)
    if not np.isfinite(gap).any():
        return GelPress(np.zeros(shape, np.float32), np.zeros(shape, bool), np.zeros(shape, np.float32),
                        0.0, 0.0)
    depth = press_depth_for_force(gap, force_n, config)
    indentation = np.maximum(np.nan_to_num(gap + depth, neginf=0.0), 0.0).astype(np.float32)
    pixel_w, pixel_h = config.pixel_size_m
    applied_n = float(indentation.sum(dtype=np.float64)) * config.spring_rate_pa_per_m * pixel_w * pixel_h
    skirt = cv2.GaussianBlur(indentation, (0, 0), sigmaX=config.smoothing_sigma_m / pixel_w,
                             sigmaY=config.smoothing_sigma_m / pixel_h, borderType=cv2.BORDER_REPLICATE)
    pressure = indentation * np.float32(config.spring_rate_pa_per_m)
    return GelPress(np.maximum(indentation, skirt), indentation > 0, pressure, depth, applied_n)
