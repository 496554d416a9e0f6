"""Synthesise the sound of one strike from an object's modes: Hertz contact, modal sum, microphone.

A striker tip hits the surface at point p along n with a given peak force. Hertz contact between
the tip and the object's material fixes the pulse: harder materials give shorter pulses, whose
wider spectrum excites high modes more (the bright ring of steel against the dull knock of
plastic). Mode i then rings with amplitude J P(f_i) (u_i(p) . n) / omega_i, where J is the
pulse's impulse, P its normalised spectrum and u_i the mass-normalised mode shape, decaying at
its Rayleigh rate. The clip is peak-normalised (as ObjectFolder's renders are) and white
microphone noise is added at a set signal-to-noise ratio.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from vamat_sensors.core.modal_analysis import ModalModel
from vamat_sensors.core.scene_object import PhysicalMaterial

#: Hertz: contact time = HERTZ_DURATION * maximum indentation / impact velocity.
HERTZ_DURATION = 2.9432


@dataclass(frozen=True)
class Striker:
    """The hammer: a spherical tip of given radius, mass and elastic properties (SI units)."""

    tip_radius_m: float = 0.005  # radius of the spherical tip
    mass_kg: float = 0.02  # moving mass of the hammer
    youngs_modulus_pa: float = 2.0e11  # hardened steel tip
    poisson_ratio: float = 0.29


@dataclass(frozen=True)
class StrikeConfig:
    """How a strike is recorded."""

    sample_rate_hz: int = 44100  # microphone sample rate
    duration_s: float = 2.0  # clip length (ObjectFolder 2.0 renders 2 s)
    snr_db: float = 40.0  # clean-signal RMS over microphone-noise RMS, dB
    peak_level: float = 0.9  # peak of the clean clip after normalisation, in (0, 1]
    striker: Striker = field(default_factory=Striker)

    def validate(self) -> StrikeConfig:
        """Return self, or raise ValueError naming the first bad field."""
        if self.sample_rate_hz <= 0:
            raise ValueError(f"sample_rate_hz must be positive, got {self.sample_rate_hz}")
        if self.duration_s <= 0.0:
            raise ValueError(f"duration_s must be positive, got {self.duration_s}")
        if not 0.0 < self.peak_level <= 1.0:
            raise ValueError(f"peak_level must be in (0, 1], got {self.peak_level}")
        if not np.isfinite(self.snr_db):
            raise ValueError("snr_db must be finite")
        return self


@dataclass(frozen=True)
class Strike:
    """One synthesised strike."""

    samples: np.ndarray  # (n,) float32 mono clip in [-1, 1]
    contact_duration_s: float  # Hertz contact time of the pulse
    mode_amplitudes: np.ndarray  # (k,) displacement amplitude of each mode at the struck point, m


def contact_duration_s(force_n: float, material: PhysicalMaterial, striker: Striker) -> float:
    """Return the Hertz contact time of a spherical tip on a flat surface reaching ``force_n``.

    With the effective modulus E* and stiffness k = 4/3 E* sqrt(R), the peak force fixes the
    indentation d = (F / k)^(2/3); energy balance 1/2 m v^2 = 2/5 k d^(5/2) gives the impact
    velocity, and the contact lasts 2.94 d / v (proportional to F^(-1/6) and E*^(-1/3)).
    """
    compliance = ((1.0 - material.poisson_ratio**2) / material.youngs_modulus_pa
                  + (1.0 - striker.poisson_ratio**2) / striker.youngs_modulus_pa)
    stiffness = 4.0 / 3.0 / compliance * np.sqrt(striker.tip_radius_m)
    indentation = (force_n / stiffness) ** (2.0 / 3.0)
    velocity = np.sqrt(4.0 * stiffness * indentation**2.5 / (5.0 * striker.mass_kg))
    return float(HERTZ_DURATION * indentation / velocity)


def pulse_spectrum(frequencies_hz: np.ndarray, duration_s: float) -> np.ndarray:
    """Return the spectrum of a half-sine pulse of the given duration, 1 at 0 Hz (real, signed).

    The phase of the symmetric pulse is a pure delay by half its duration, applied separately.
    """
    x = 2.0 * np.asarray(frequencies_hz, dtype=np.float64) * duration_s
    near_pole = np.isclose(x, 1.0)
    safe = np.where(near_pole, 0.0, x)
    return np.where(near_pole, np.pi / 4.0, np.cos(np.pi * safe / 2.0) / (1.0 - safe**2))


def modal_gains(model: ModalModel, point_m: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Return (u_i(p) . n) / omega_i for every mode: displacement per unit impulse, m / (N s)."""
    shapes = model.displacement_at(point_m)  # (3, k)
    omega = 2.0 * np.pi * model.frequencies_hz
    return (np.asarray(direction, dtype=np.float64) @ shapes) / omega


def damped_modes(amplitudes: np.ndarray, frequencies_hz: np.ndarray, damping_1_s: np.ndarray,
                 delay_s: float, n_samples: int, sample_rate_hz: float) -> np.ndarray:
    """Return sum_i a_i exp(-d_i t') sin(2 pi f_i t'), t' = t - delay (zero before), as float64.

    Each mode is a complex exponential z_i^n; the clip is cut into blocks of B samples, so the
    whole sum is one complex matrix product (blocks x modes) @ (modes x B), a BLAS call. The
    product is small: one BLAS thread is 30 times faster than several fighting for loaded cores.
    """
    rates = -np.asarray(damping_1_s, dtype=np.float64) + 2j * np.pi * np.asarray(frequencies_hz)
    block = max(int(np.ceil(np.sqrt(n_samples))), 1)
    n_blocks = -(-n_samples // block)
    within = np.exp(np.outer(rates, np.arange(block) / sample_rate_hz))  # (k, B)
    starts = np.arange(n_blocks) * block / sample_rate_hz - delay_s
    weights = np.asarray(amplitudes, dtype=np.float64) * np.exp(np.outer(starts, rates))  # (blocks, k)
    with threadpool_limits(limits=1, user_api="blas"):
        signal = (weights @ within).imag.ravel()[:n_samples]
    signal[np.arange(n_samples) < delay_s * sample_rate_hz] = 0.0
    return signal


def synthesize_strike(model: ModalModel, material: PhysicalMaterial, point_m: np.ndarray,
                      direction: np.ndarray, force_n: float, config: StrikeConfig,
                      rng: np.random.Generator) -> Strike:
    """Render the microphone clip of one strike (point on the surface, unit direction into it)."""
    duration = contact_duration_s(force_n, material, config.striker)
    impulse_n_s = 2.0 * force_n * duration / np.pi  # integral of the half-sine pulse
    amplitudes = impulse_n_s * pulse_spectrum(model.frequencies_hz, duration) * modal_gains(
        model, point_m, direction)
    n_samples = int(round(config.duration_s * config.sample_rate_hz))
    clean = damped_modes(amplitudes, model.frequencies_hz, model.damping_1_s, duration / 2.0,
                         n_samples, config.sample_rate_hz)
    peak = float(np.abs(clean).max(initial=0.0))
    if peak > 0.0:
        clean *= config.peak_level / peak
    noise_rms = float(np.sqrt(np.mean(clean**2))) / 10.0 ** (config.snr_db / 20.0)
    noisy = clean + rng.normal(0.0, 1.0, n_samples) * noise_rms
    return Strike(samples=np.clip(noisy, -1.0, 1.0).astype(np.float32), contact_duration_s=duration,
                  mode_amplitudes=amplitudes)
