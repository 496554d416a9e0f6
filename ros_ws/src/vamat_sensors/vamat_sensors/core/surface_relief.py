"""An object's surface micro-relief as a solid texture, and the part of it a pressed gel shows.

The relief is drawn from the object's ``SurfaceTexture`` statistics (RMS height, dominant
wavelength, anisotropy, seed): nothing here knows which material or finish it belongs to, so
wood grain and glaze differ only because their statistics do. It is evaluated in the *object's*
coordinates, so the same spot always feels the same whichever way the sensor comes.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from vamat_sensors.core.gel import GelConfig
from vamat_sensors.core.gel_relief import conformity, full_contact_pressure_pa
from vamat_sensors.core.scene_object import SurfaceTexture

#: Plane waves summed into a micro-relief; more gives a less periodic relief, costs linearly.
RELIEF_WAVES = 40


@dataclass(frozen=True)
class ReliefWaves:
    """A solid micro-relief as a sum of plane waves: height = sum a cos(k . p + phase)."""

    wave_vectors: np.ndarray  # Kx3, radians per metre, object frame
    phases: np.ndarray  # K
    amplitude_m: float  # per wave

    def height(self, origin: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """Return the relief height (metres, along the normal) at object-frame points origin + offsets."""
        if self.amplitude_m == 0.0 or len(offsets) == 0:
            return np.zeros(len(offsets), np.float64)
        return (np.cos(self._arguments(origin, offsets)) * np.float32(self.amplitude_m)).sum(axis=0,
                                                                                            dtype=np.float64)

    def on_gel(self, origin: np.ndarray, rotation: np.ndarray, offsets: np.ndarray, height_slopes: np.ndarray,
               pixel_m: tuple[float, float], pressure_pa: np.ndarray, gel: GelConfig) -> GelRelief:
        """Return the relief the pressed gel takes on at N pixels, as the camera samples it.

        The surface points under the pixels are ``origin`` + ``offsets`` (Nx3, object frame;
        ``origin`` is the sensor's position, ``rotation`` its 3x3 orientation), ``height_slopes``
        the Nx2 slopes of the shape's height under the gel along the image's x and y. Each wave
        is scaled by the gel's conformity to it under the local pressure (``gel_relief``: its
        wave number across the optical axis and its amplitude set the pressure of complete
        contact) and by the pixel's footprint, a box of ``pixel_m`` (width, height): the
        main lobe of its sinc at the wave's frequency across the image (waves shorter than a
        pixel average out; between one and two pixels they alias, as in a camera without an
        optical low-pass filter). Slopes are the exact derivatives of the sampled waves, as the
        gel's surface has them: the LEDs light the surface, not a finite difference of pixels.
        """
        axis = rotation[:, 2]
        full_contact = full_contact_pressure_pa(self.amplitude_m, self._across(axis), gel)
        shares = conformity(np.asarray(pressure_pa, np.float64)[None, :], full_contact[:, None])
        k_x, k_y, k_z = (self.wave_vectors @ rotation).T.astype(np.float32)  # per wave, sensor frame
        slope_x = np.asarray(height_slopes[:, 0], np.float32)
        slope_y = np.asarray(height_slopes[:, 1], np.float32)
        # Frequencies across the image of each wave at each pixel: the surface under the gel
        # may be tilted, so moving along x also moves along z by -slope.
        across_x = k_x[:, None] - k_z[:, None] * slope_x[None, :]
        across_y = k_y[:, None] - k_z[:, None] * slope_y[None, :]
        amplitudes = (self.amplitude_m * shares).astype(np.float32)
        amplitudes *= footprint(across_x, pixel_m[0]) * footprint(across_y, pixel_m[1])
        argument = self._arguments(origin, offsets)
        height = (np.cos(argument) * amplitudes).sum(axis=0, dtype=np.float64)
        sine = np.sin(argument, out=argument)
        sine *= amplitudes
        return GelRelief(height, -(sine * across_x).sum(axis=0, dtype=np.float64),
                         -(sine * across_y).sum(axis=0, dtype=np.float64))

    def _across(self, view_axis: np.ndarray) -> np.ndarray:
        """Return each wave's wave number in the plane normal to ``view_axis``."""
        along = (self.wave_vectors * view_axis).sum(axis=1)
        return np.sqrt(np.maximum((self.wave_vectors**2).sum(axis=1) - along**2, 0.0))

    def _arguments(self, origin: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """Return the K x N phases k . (origin + offset) + phase_k, float32.

        The phase at ``origin`` is taken in float64 and the Nx3 ``offsets`` (a few cm at most)
        in float32, which is exact enough and several times faster. Small products are written
        out rather than left to BLAS, whose threads cost more than the work here.
        """
        k = self.wave_vectors.astype(np.float32)
        start = (self.wave_vectors * origin).sum(axis=1) + self.phases
        local = np.asarray(offsets, dtype=np.float32)
        argument = k[:, 0:1] * local[:, 0]
        argument += k[:, 1:2] * local[:, 1]
        argument += k[:, 2:3] * local[:, 2]
        argument += start.astype(np.float32)[:, None]
        return argument


@dataclass(frozen=True)
class GelRelief:
    """The micro-relief on the pressed gel at N pixels: height and its slopes (sensor frame)."""

    height_m: np.ndarray  # N, towards the camera
    slope_x: np.ndarray  # N, d height / d x
    slope_y: np.ndarray  # N, d height / d y


def footprint(frequency: np.ndarray, pixel_m: float) -> np.ndarray:
    """Return the response of a box pixel of width ``pixel_m`` to a wave of ``frequency`` (rad/m).

    The main lobe of sin(f p / 2) / (f p / 2); zero beyond it (a wave shorter than the pixel).
    """
    half = np.abs(frequency) * np.float32(pixel_m / 2.0)
    return np.where(half < np.pi, np.sinc(half / np.pi), 0.0).astype(np.float32)


@functools.lru_cache(maxsize=256)
def relief_waves(surface: SurfaceTexture) -> ReliefWaves:
    """Draw an object's micro-relief from its texture statistics, seeded by ``surface.seed``.

    Wave numbers scatter log-normally around 2 pi / wavelength. Anisotropy pulls the wave
    vectors into the plane normal to a seeded fibre axis, so ridges run along that axis: a
    solid texture, like wood whose grain shows as lines on every cut, or the lay of a brushed
    sheet. The amplitude makes the relief's RMS equal ``roughness_rms_m``.
    """
    if not (surface.roughness_rms_m >= 0 and surface.wavelength_m > 0 and 0 <= surface.anisotropy <= 1):
        raise ValueError(f"invalid surface texture {surface}")
    rng = np.random.default_rng(surface.seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    directions = rng.normal(size=(RELIEF_WAVES, 3))
    directions -= surface.anisotropy * np.outer(directions @ axis, axis)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    wave_numbers = 2.0 * np.pi / surface.wavelength_m * np.exp(0.35 * rng.normal(size=RELIEF_WAVES))
    phases = rng.uniform(0.0, 2.0 * np.pi, RELIEF_WAVES)
    amplitude = surface.roughness_rms_m * np.sqrt(2.0 / RELIEF_WAVES)
    return ReliefWaves(directions * wave_numbers[:, None], phases, float(amplitude))
