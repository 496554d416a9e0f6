"""Strike synthesis: mode nodes, Hertz contact, brightness with hardness, noise level, determinism."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh

from vamat_sensors.core.impact_sound import (
    StrikeConfig,
    Striker,
    contact_duration_s,
    damped_modes,
    modal_gains,
    pulse_spectrum,
    synthesize_strike,
)
from vamat_sensors.core.modal_analysis import ModalCache, ModalModel, compute_modes
from vamat_sensors.core.scene_object import PhysicalMaterial

STEEL = PhysicalMaterial(7850.0, 2.0e11, 0.29, 5.0, 3e-8)
PLASTIC = PhysicalMaterial(1070.0, 1.4e9, 0.35, 30.0, 1e-6)
CERAMIC = PhysicalMaterial(2700.0, 7.2e10, 0.19, 6.0, 1e-7)
WOOD = PhysicalMaterial(750.0, 1.1e10, 0.25, 60.0, 2e-6)
BAR_LENGTH_M, BAR_SIDE_M, RESOLUTION = 0.2, 0.02, 30


@pytest.fixture(scope="module")
def bar_modes() -> ModalModel:
    return compute_modes(trimesh.creation.box((BAR_LENGTH_M, BAR_SIDE_M, BAR_SIDE_M)), STEEL, RESOLUTION,
                         n_modes=16)


def mirror_symmetry(model: ModalModel) -> np.ndarray:
    """Return <R u(-x), u> / <u, u> per mode: +1 for modes symmetric about x = 0, -1 antisymmetric."""
    ijk = model.node_ijk
    lookup = {tuple(row): n for n, row in enumerate(ijk.tolist())}
    mirrored = np.array([lookup[(RESOLUTION - i, j, k)] for i, j, k in ijk.tolist()])
    shapes = model.mode_shapes.astype(np.float64)
    reflected = shapes[mirrored] * np.array([-1.0, 1.0, 1.0])[None, :, None]
    return np.einsum("nak,nak->k", reflected, shapes) / np.einsum("nak,nak->k", shapes, shapes)


def test_strike_at_a_node_does_not_excite_the_mode(bar_modes: ModalModel) -> None:
    """The bar's centre is a node of every mode antisymmetric about it (2nd bending, 1st torsion)."""
    symmetry = mirror_symmetry(bar_modes)
    assert np.all(np.abs(np.abs(symmetry) - 1.0) < 1e-3), symmetry
    antisymmetric = symmetry < 0
    assert antisymmetric[2:4].all()  # the second bending pair
    down = np.array([0.0, 0.0, -1.0])
    centre = np.abs(modal_gains(bar_modes, np.array([0.0, 0.0, BAR_SIDE_M / 2]), down))
    off_centre = np.abs(modal_gains(bar_modes, np.array([0.07, 0.0, BAR_SIDE_M / 2]), down))
    assert centre[antisymmetric].max() < 1e-4 * centre.max()
    assert off_centre[2:4].max() > 1e-2 * off_centre.max()


@pytest.mark.parametrize("force_n", [0.5, 10.0, 80.0])
def test_harder_materials_give_shorter_contacts(force_n: float) -> None:
    materials = (STEEL, CERAMIC, WOOD, PLASTIC)
    durations = [contact_duration_s(force_n, material, Striker()) for material in materials]
    assert durations == sorted(durations)
    assert 1e-5 < durations[0] < durations[-1] < 5e-3


def test_contact_duration_scales_as_force_to_minus_one_sixth() -> None:
    ratio = contact_duration_s(50.0, STEEL, Striker()) / contact_duration_s(5.0, STEEL, Striker())
    assert ratio == pytest.approx(10.0 ** (-1.0 / 6.0), rel=1e-9)


def test_pulse_spectrum_of_half_sine() -> None:
    duration = 1e-4
    spectrum = pulse_spectrum(np.array([0.0, 0.5 / duration, 1.5 / duration]), duration)
    assert spectrum == pytest.approx([1.0, np.pi / 4.0, 0.0], abs=1e-12)
    near = pulse_spectrum(np.array([0.5 / duration * (1 + 1e-7)]), duration)
    assert near[0] == pytest.approx(np.pi / 4.0, rel=1e-5)  # continuous through the removable pole


def test_damped_modes_match_the_closed_form() -> None:
    rate_hz, amplitudes = 44100.0, np.array([1.0, -0.5, 0.25])
    frequencies, damping = np.array([440.0, 1234.5, 9000.0]), np.array([3.0, 40.0, 200.0])
    delay = 3.3 / rate_hz
    signal = damped_modes(amplitudes, frequencies, damping, delay, 5000, rate_hz)
    t = np.arange(5000) / rate_hz - delay
    expected = np.where(t >= 0, (amplitudes[:, None] * np.exp(-np.outer(damping, t))
                                 * np.sin(2 * np.pi * np.outer(frequencies, t))).sum(axis=0), 0.0)
    assert signal == pytest.approx(expected, abs=1e-9)


def energy_above(samples: np.ndarray, rate_hz: float, cutoff_hz: float) -> float:
    """Return the fraction of the clip's energy above ``cutoff_hz``."""
    power = np.abs(np.fft.rfft(samples)) ** 2
    return float(power[np.fft.rfftfreq(len(samples), 1.0 / rate_hz) > cutoff_hz].sum() / power.sum())


def test_clip_format_and_peak(bar_modes: ModalModel) -> None:
    config = StrikeConfig()
    strike = synthesize_strike(bar_modes, STEEL, np.array([0.07, 0.0, 0.01]), np.array([0.0, 0.0, -1.0]),
                               10.0, config, np.random.default_rng(0))
    assert strike.samples.dtype == np.float32
    assert strike.samples.shape == (88200,)
    assert np.abs(strike.samples).max() == pytest.approx(config.peak_level, abs=0.02)


def test_clip_rings_at_the_mode_frequencies(bar_modes: ModalModel) -> None:
    """The spectral peaks of the clip are the bar's modes (FFT bins of 0.5 Hz)."""
    strike = synthesize_strike(bar_modes, STEEL, np.array([0.095, 0.0, 0.01]), np.array([0.0, 0.0, -1.0]),
                               10.0, StrikeConfig(snr_db=60.0), np.random.default_rng(0))
    spectrum = np.abs(np.fft.rfft(strike.samples))
    frequencies = np.fft.rfftfreq(len(strike.samples), 1.0 / 44100)
    peak_hz = frequencies[np.argmax(spectrum)]
    assert np.min(np.abs(bar_modes.frequencies_hz - peak_hz)) < 1.0
    assert peak_hz == pytest.approx(bar_modes.frequencies_hz[0], abs=1.0)  # the lowest rings loudest


def test_harder_strike_sounds_brighter(bar_modes: ModalModel) -> None:
    """A softer contact lengthens the pulse, whose narrower spectrum filters out the high modes.

    Steel tip: about 150 us (first spectral zero near 10 kHz); a tip of E = 20 GPa: about 250 us
    (zero near 6 kHz), so the bar's modes at 6.8 and 7.5 kHz lose most of their energy.
    """
    point, down = np.array([0.095, 0.0, 0.01]), np.array([0.0, 0.0, -1.0])
    quiet = StrikeConfig(snr_db=200.0)
    soft = replace(quiet, striker=Striker(youngs_modulus_pa=2e10, poisson_ratio=0.3))
    hard = synthesize_strike(bar_modes, STEEL, point, down, 10.0, quiet, np.random.default_rng(0))
    damped = synthesize_strike(bar_modes, STEEL, point, down, 10.0, soft, np.random.default_rng(0))
    assert damped.contact_duration_s > 1.5 * hard.contact_duration_s
    assert energy_above(hard.samples, 44100, 4000.0) > 2.0 * energy_above(damped.samples, 44100, 4000.0)


@pytest.mark.parametrize("snr_db", [10.0, 30.0])
def test_microphone_noise_has_the_set_snr(bar_modes: ModalModel, snr_db: float) -> None:
    point, down = np.array([0.07, 0.0, 0.01]), np.array([0.0, 0.0, -1.0])
    clean = synthesize_strike(bar_modes, STEEL, point, down, 10.0, StrikeConfig(snr_db=300.0),
                              np.random.default_rng(1)).samples.astype(np.float64)
    noisy = synthesize_strike(bar_modes, STEEL, point, down, 10.0, StrikeConfig(snr_db=snr_db),
                              np.random.default_rng(1)).samples.astype(np.float64)
    measured = 20 * np.log10(np.sqrt(np.mean(clean**2)) / np.sqrt(np.mean((noisy - clean) ** 2)))
    assert measured == pytest.approx(snr_db, abs=0.3)


def test_same_seed_same_clip(bar_modes: ModalModel) -> None:
    args = (bar_modes, STEEL, np.array([0.07, 0.0, 0.01]), np.array([0.0, 0.0, -1.0]), 10.0, StrikeConfig())
    first = synthesize_strike(*args, np.random.default_rng(7)).samples
    assert first.tobytes() == synthesize_strike(*args, np.random.default_rng(7)).samples.tobytes()
    assert first.tobytes() != synthesize_strike(*args, np.random.default_rng(8)).samples.tobytes()


def test_strikes_from_computed_and_from_cached_modes_are_identical(tmp_path: Path) -> None:
    """A fresh clone computes the modes, a later run loads them: the clips must not differ by a bit."""
    # Curved, unlike a box: struck points fall inside voxels, not on their faces (exact weights).
    rod = trimesh.creation.cylinder(radius=0.02, height=0.1, sections=24)
    computed = ModalCache(tmp_path).modes(rod, STEEL, 12, n_modes=8)  # the cache is empty: computes
    cached = ModalCache(tmp_path).modes(rod, STEEL, 12, n_modes=8)  # loads what the first stored
    points, faces = trimesh.sample.sample_surface(rod, 8, seed=0)
    config = StrikeConfig(duration_s=0.2)
    for point, face in zip(points, faces, strict=True):
        direction = -rod.face_normals[face]
        cold, warm = (synthesize_strike(model, STEEL, point, direction, 10.0, config,
                                        np.random.default_rng(3)) for model in (computed, cached))
        assert np.array_equal(cold.mode_amplitudes, warm.mode_amplitudes), point
        assert np.array_equal(cold.samples, warm.samples), point


def test_invalid_config_is_rejected() -> None:
    with pytest.raises(ValueError, match="peak_level"):
        StrikeConfig(peak_level=1.5).validate()
