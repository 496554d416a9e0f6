"""Shade a deformed DIGIT gel as its camera sees it: three coloured LEDs, Phong, background, noise.

The camera sits ``camera_distance_m`` behind the gel on the optical axis; the red, green and
blue LEDs sit on a ring of ``light_radius_m`` at 30, 150 and 270 degrees (measured in the
optical frame from x towards y, i.e. clockwise in the image), as in TACTO's DIGIT
configuration, ``light_depth_m`` behind the gel: nearer to it than the camera, so they light it
at a slant as DIGIT's LEDs at the gel's rim do, which makes small slopes show. Each gel pixel
is a point of the gel surface with a normal from the deformation's gradient (plus the exact
slopes of micro-relief, which finite differences of pixels would blunt); it is lit by the three
point lights (Lambert ``kd`` plus a little Phong ``ks``/``shininess``, inverse-square fall-off
relative to the gel centre). For small slopes the Lambert term changes in proportion to the
slope along each light's direction: the photometric response of GelSight-type sensors.

As TACTO does, the output is the difference between this render and the render of the
undeformed gel, blurred, added to a background image of the sensor at rest; the background is
made here once from the same lights over a grey gel (ambient 0.8, so contact brightens and
darkens it in the LEDs' colours) with a fixed pattern of coating imperfections, then Gaussian
pixel noise (``noise_std`` of 255, drawn from the caller's generator) is added.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vamat_sensors.core.gel import GelConfig, pixel_grid


@dataclass(frozen=True)
class ShadingConfig:
    """Optics of the DIGIT-like sensor."""

    camera_distance_m: float = 0.015  # camera behind the gel plane
    light_radius_m: float = 0.02  # LED ring radius
    light_depth_m: float = 0.008  # LEDs behind the gel plane: low, so they light the gel at a slant
    light_angles_deg: tuple[float, float, float] = (30.0, 150.0, 270.0)  # red, green, blue
    light_colors_rgb: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                                                (0.0, 0.0, 1.0))
    diffuse: float = 0.5  # Lambert coefficient kd
    specular: float = 0.15  # Phong coefficient ks
    shininess: float = 5.0  # Phong exponent
    ambient: float = 0.8  # ambient level of the background's grey gel
    background_light: float = 0.5  # share of the LEDs' light in the background (the diffuser evens it out)
    gel_albedo_rgb: tuple[float, float, float] = (0.62, 0.60, 0.58)  # coating colour
    contrast: float = 2.0  # gain of the contact render over the background (the camera's exposure)
    blur_sigma_px: float = 0.7  # blur of the contact difference (TACTO blurs its 120 x 160 by 7 x 7)
    noise_std: float = 7.0  # Gaussian pixel noise, levels of 255
    background_seed: int = 20240  # fixes the coating imperfections of the background

    def validate(self) -> ShadingConfig:
        """Return self, or raise ValueError naming the first invalid field."""
        if len(self.light_angles_deg) != len(self.light_colors_rgb):
            raise ValueError("give one colour per light angle")
        for name in ("camera_distance_m", "light_radius_m", "light_depth_m", "shininess"):
            if not getattr(self, name) > 0:
                raise ValueError(f"shading {name} must be positive, got {getattr(self, name)}")
        for name in ("diffuse", "specular", "ambient", "background_light", "contrast", "blur_sigma_px",
                     "noise_std"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"shading {name} must not be negative, got {value}")
        return self


class TactileShader:
    """Renders gel deformations to rgb8 images for one gel geometry; build once, shade many."""

    def __init__(self, gel: GelConfig, config: ShadingConfig) -> None:
        self._gel = gel.validate()
        self._config = config.validate()
        x, y = pixel_grid(gel)
        self._x = x.astype(np.float32)
        self._y = y.astype(np.float32)
        angles = np.radians(np.asarray(config.light_angles_deg, dtype=np.float64))
        radius = config.light_radius_m
        self._lights = np.stack([radius * np.cos(angles), radius * np.sin(angles),
                                 np.full(angles.shape, -config.light_depth_m)], axis=1).astype(np.float32)
        self._colors = np.asarray(config.light_colors_rgb, dtype=np.float32)
        self._centre_distance2 = float(radius**2 + config.light_depth_m**2)
        self._flat = self.render(np.zeros(x.shape, np.float32))
        self.background = self._make_background()

    def render(self, deformation_m: np.ndarray,
               relief_slopes: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Return HxWx3 float32 radiance of the gel pushed towards the camera by ``deformation_m``.

        The surface's slopes are the deformation's finite differences plus ``relief_slopes``
        (HxW along x and y), the exact slopes of detail finer than finite differences keep.
        Works on HxW planes per component: small last axes make numpy slow.
        """
        pixel_w, pixel_h = self._gel.pixel_size_m
        depth = deformation_m.astype(np.float32)
        slope_y, slope_x = np.gradient(depth, pixel_h, pixel_w)
        if relief_slopes is not None:
            slope_x += relief_slopes[0]
            slope_y += relief_slopes[1]
        # The gel surface is z = -depth; its unit normal facing the camera is (-dz/dx, -dz/dy, -1) / norm.
        inverse_norm = 1.0 / np.sqrt(slope_x**2 + slope_y**2 + 1.0)
        nx, ny, nz = -slope_x * inverse_norm, -slope_y * inverse_norm, -inverse_norm
        vx, vy, vz = -self._x, -self._y, depth - self._config.camera_distance_m
        inverse_view = 1.0 / np.sqrt(vx**2 + vy**2 + vz**2)
        n_dot_v = (nx * vx + ny * vy + nz * vz) * inverse_view
        radiance = np.zeros((3,) + depth.shape, np.float32)
        for (light_x, light_y, light_z), color in zip(self._lights, self._colors, strict=True):
            lx, ly, lz = light_x - self._x, light_y - self._y, light_z + depth
            distance2 = lx**2 + ly**2 + lz**2
            inverse_distance = 1.0 / np.sqrt(distance2)
            lambert = np.clip((nx * lx + ny * ly + nz * lz) * inverse_distance, 0.0, None)
            # Phong: the mirror direction r = 2 (n.l) n - l, so r.v = 2 (n.l)(n.v) - l.v.
            l_dot_v = (lx * vx + ly * vy + lz * vz) * inverse_distance * inverse_view
            mirror = np.clip(2.0 * lambert * n_dot_v - l_dot_v, 0.0, None)
            phong = np.where(lambert > 0, mirror**self._config.shininess, 0.0)
            intensity = (self._config.diffuse * lambert + self._config.specular * phong) * (
                self._centre_distance2 / distance2)
            for channel in np.flatnonzero(color):
                radiance[channel] += color[channel] * intensity
        return np.ascontiguousarray(radiance.transpose(1, 2, 0))

    def shade(self, deformation_m: np.ndarray, rng: np.random.Generator,
              relief_slopes: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Return the HxWx3 uint8 tactile image of a deformation, with noise drawn from ``rng``."""
        radiance = self.render(deformation_m, relief_slopes)
        difference = (radiance - self._flat) * (255.0 * self._config.contrast)
        if self._config.blur_sigma_px > 0:
            difference = cv2.GaussianBlur(difference, (0, 0), sigmaX=self._config.blur_sigma_px,
                                          borderType=cv2.BORDER_REPLICATE)
        noise = rng.normal(0.0, self._config.noise_std, size=difference.shape).astype(np.float32)
        return np.clip(np.rint(self.background + difference + noise), 0, 255).astype(np.uint8)

    def _make_background(self) -> np.ndarray:
        """Return the HxWx3 float32 image of the gel at rest (levels of 255), fixed per config."""
        albedo = np.asarray(self._config.gel_albedo_rgb, dtype=np.float32)
        radius = np.hypot(self._x / self._gel.width_m, self._y / self._gel.height_m)
        vignette = (1.0 - 0.35 * radius**2)[..., None]
        base = (self._config.ambient * albedo + self._config.background_light * self._flat) * vignette
        rng = np.random.default_rng(self._config.background_seed)
        blotches = cv2.GaussianBlur(rng.normal(0.0, 1.0, base.shape[:2]).astype(np.float32), (0, 0), 3.0)
        blotches /= max(float(blotches.std()), 1e-6)
        specks = rng.normal(0.0, 0.006, base.shape).astype(np.float32)
        return np.clip(255.0 * (base * (1.0 + 0.03 * blotches[..., None]) + specks), 0.0, 255.0)
