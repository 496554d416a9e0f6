"""A signal baseline: hand-made features of each sample and a linear classifier on them.

It answers "how much of the available signal do the networks reach?": features a person would
try first, colour and texture statistics for images (vision, touch) and band energies and
decay rates for sound, standardised and classified by multinomial logistic regression
(scikit-learn), trained on the same folds as the networks.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy import signal
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler

#: Gaussian scales (pixels) whose differences measure texture energy from fine to coarse.
TEXTURE_SIGMAS_PX = (0.7, 1.4, 2.8, 5.6, 11.2)
#: Edges (Hz) of the sound bands whose energy and decay rate describe a strike.
AUDIO_BAND_EDGES_HZ = np.geomspace(60.0, 18000.0, 17)
AUDIO_FLOOR_DB = -60.0  # below the band's peak: the decay fit ignores quieter frames


def image_features(image: np.ndarray) -> np.ndarray:
    """Return colour and texture statistics of an HxWx3 uint8 image (45 values)."""
    rgb = np.asarray(image, dtype=np.uint8)
    pixels = rgb.reshape(-1, 3).astype(np.float32) / 255.0
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL).reshape(-1, 3).astype(np.float32) / 255.0
    hue = 2.0 * np.pi * hsv[:, 0]
    saturation = hsv[:, 1]
    hue_histogram = np.histogram(hsv[:, 0], bins=8, range=(0.0, 1.0), weights=saturation)[0]
    hue_histogram = hue_histogram / max(float(hue_histogram.sum()), 1e-9)
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    gx, gy = cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1)
    magnitude = np.hypot(gx, gy).ravel()
    angle = np.mod(np.arctan2(gy, gx).ravel(), np.pi)
    orientation = np.histogram(angle, bins=8, range=(0.0, np.pi), weights=magnitude)[0]
    orientation = orientation / max(float(orientation.sum()), 1e-9)
    blurred = [cv2.GaussianBlur(grey, (0, 0), sigma) for sigma in TEXTURE_SIGMAS_PX]
    band_energy = [float(np.mean((a - b) ** 2)) for a, b in zip([grey, *blurred[:-1]], blurred, strict=True)]
    return np.concatenate(
        [
            pixels.mean(axis=0),
            pixels.std(axis=0),
            [np.mean(np.cos(hue) * saturation), np.mean(np.sin(hue) * saturation)],
            hsv[:, 1:].mean(axis=0),
            hsv[:, 1:].std(axis=0),
            hue_histogram,
            [magnitude.mean(), magnitude.std(), *np.percentile(magnitude, [50, 90, 99])],
            [float(cv2.Laplacian(grey, cv2.CV_32F).var())],
            orientation,
            np.log10(np.asarray(band_energy) + 1e-9),
        ]
    ).astype(np.float32)


def audio_features(clip: np.ndarray, sample_rate_hz: int) -> np.ndarray:
    """Return band energies, band decay rates and spectral shape of a mono clip (38 values).

    Energies are relative to the clip's total (dB), so the strike's loudness does not count;
    a band's decay rate (dB/s) is the slope of its energy over the frames within
    ``AUDIO_FLOOR_DB`` of its peak, after the peak.
    """
    samples = np.asarray(clip, dtype=np.float64)
    if samples.ndim == 2:
        samples = samples.mean(axis=1)
    frequencies, times, spectrum = signal.stft(samples, fs=sample_rate_hz, nperseg=1024, noverlap=768)
    power = np.abs(spectrum) ** 2
    edges = AUDIO_BAND_EDGES_HZ[sample_rate_hz / 2.0 > AUDIO_BAND_EDGES_HZ]
    bands = np.stack(
        [
            power[(frequencies >= lo) & (frequencies < hi)].sum(axis=0)
            for lo, hi in zip(edges[:-1], edges[1:], strict=True)
        ]
    )
    bands = np.pad(bands, ((0, len(AUDIO_BAND_EDGES_HZ) - len(edges)), (0, 0)))
    total = bands.sum() + 1e-20
    energies_db = 10.0 * np.log10(bands.sum(axis=1) / total + 1e-12)
    decay = np.array([band_decay_db_per_s(10.0 * np.log10(band + 1e-20), times) for band in bands])
    spectrum_mean = power.mean(axis=1)
    weights = spectrum_mean / (spectrum_mean.sum() + 1e-20)
    centroid = float((weights * frequencies).sum())
    spread = float(np.sqrt((weights * (frequencies - centroid) ** 2).sum()))
    rolloff = float(frequencies[min(np.searchsorted(np.cumsum(weights), 0.85), len(frequencies) - 1)])
    peaks = frequencies[np.argsort(spectrum_mean)[-3:][::-1]]
    shape = np.log10(np.array([centroid, spread, rolloff, *peaks]) + 1.0)
    envelope_db = 10.0 * np.log10(power.sum(axis=0) + 1e-20)
    return np.concatenate(
        [energies_db, decay / 100.0, shape, [band_decay_db_per_s(envelope_db, times) / 100.0]]
    ).astype(np.float32)


def band_decay_db_per_s(level_db: np.ndarray, times_s: np.ndarray) -> float:
    """Return the slope (dB/s) of a level over time from its peak until it falls below the floor."""
    peak = int(np.argmax(level_db))
    tail = level_db[peak:]
    loud = tail >= tail[0] + AUDIO_FLOOR_DB
    end = int(np.argmin(loud)) if not loud.all() else len(tail)
    if end < 3:
        return 0.0
    return float(np.polyfit(times_s[peak : peak + end], tail[:end], 1)[0])


def sample_features(modality: str, raw: np.ndarray, sample_rate_hz: int) -> np.ndarray:
    """Return the baseline's features of one raw sample of ``modality``."""
    return audio_features(raw, sample_rate_hz) if modality == "audio" else image_features(raw)


def linear_classifier(seed: int) -> Pipeline:
    """Return the baseline's classifier: standardised features, multinomial logistic regression."""
    return make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=5000, random_state=seed))


def class_probabilities(model: Pipeline, features: np.ndarray, n_classes: int) -> np.ndarray:
    """Return (N, n_classes) probabilities; classes absent from the training fold get 0."""
    out = np.zeros((len(features), n_classes), dtype=np.float32)
    if len(features):
        out[:, model.classes_] = model.predict_proba(features)
    return out
