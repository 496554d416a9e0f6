"""Procedural, tileable texture images: wood grain, glaze speckle, brushed and cast metal, paint.

A texture is a square HxWx3 uint8 image of (mostly grey) luminance detail; the renderer
multiplies it by the object's base colour, so one texture kind serves every colour. All noise
is filtered with wrap-around borders (scipy.ndimage, ``mode="wrap"``) and every periodic term
has a whole number of periods per tile, so textures tile without seams on a UV-wrapped mesh.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import ndimage

TextureGenerator = Callable[[np.random.Generator, int], np.ndarray]


def periodic_noise(rng: np.random.Generator, size: int, sigma_px: float | tuple[float, float]) -> np.ndarray:
    """Return tileable smooth noise of zero mean and unit standard deviation (size x size)."""
    noise = ndimage.gaussian_filter(rng.standard_normal((size, size)), sigma_px, mode="wrap")
    return (noise - noise.mean()) / max(float(noise.std()), 1e-12)


def to_image(luminance: np.ndarray) -> np.ndarray:
    """Convert a luminance map in [0, 1] to a grey uint8 RGB image."""
    grey = np.round(np.clip(luminance, 0.0, 1.0) * 255.0).astype(np.uint8)
    return np.repeat(grey[:, :, None], 3, axis=2)


def wood_grain(rng: np.random.Generator, size: int) -> np.ndarray:
    """Growth lines along x, warped by low-frequency noise, with fine pores along the grain."""
    rings = int(rng.integers(5, 14))
    y = np.arange(size)[:, None] / size
    warp = periodic_noise(rng, size, size / 8) * rng.uniform(0.15, 0.4)
    phase = 2 * np.pi * (rings * y + warp)
    latewood = (0.5 + 0.5 * np.sin(phase)) ** rng.uniform(3.0, 6.0)  # sharp dark late-wood lines
    pores = periodic_noise(rng, size, (0.6, 6.0))  # elongated along the grain (x)
    luminance = 0.95 - 0.35 * latewood + 0.04 * pores
    return to_image(luminance)


def glaze_speckle(rng: np.random.Generator, size: int) -> np.ndarray:
    """A near-uniform glaze with slow pooling and scattered dark iron specks (stoneware)."""
    pooling = periodic_noise(rng, size, size / 6)
    specks = rng.random((size, size)) < rng.uniform(0.002, 0.012)
    if rng.random() < 0.5:  # some clays throw 2x2 specks; rolled so the tile still wraps
        specks = specks | np.roll(specks, 1, axis=0) | np.roll(specks, 1, axis=1)
    luminance = 0.94 + 0.03 * pooling - 0.45 * specks
    return to_image(luminance)


def brushed_metal(rng: np.random.Generator, size: int) -> np.ndarray:
    """Fine straight streaks along x, as left by an abrasive belt."""
    streaks = periodic_noise(rng, size, (0.5, size / 4))
    sheen = periodic_noise(rng, size, size / 5)
    luminance = 0.82 + 0.07 * streaks + 0.04 * sheen
    return to_image(luminance)


def cast_metal(rng: np.random.Generator, size: int) -> np.ndarray:
    """Mottled sand-cast surface with small pits."""
    mottle = periodic_noise(rng, size, 3.0)
    grit = periodic_noise(rng, size, 0.7)
    pits = ndimage.gaussian_filter((rng.random((size, size)) < 0.01).astype(float), 0.8, mode="wrap")
    luminance = 0.72 + 0.08 * mottle + 0.06 * grit - 2.0 * pits
    return to_image(luminance)


def painted(rng: np.random.Generator, size: int) -> np.ndarray:
    """A smooth coat of paint or enamel: almost flat, with faint brush or spray variation."""
    luminance = 0.96 + 0.015 * periodic_noise(rng, size, size / 10)
    return to_image(luminance)


def matte(rng: np.random.Generator, size: int) -> np.ndarray:
    """A mould-textured plastic surface: fine isotropic grain that scatters the light."""
    luminance = 0.9 + 0.05 * periodic_noise(rng, size, 0.8) + 0.02 * periodic_noise(rng, size, size / 8)
    return to_image(luminance)


def clear(rng: np.random.Generator, size: int) -> np.ndarray:
    """Clear or tinted moulded polymer: bright, with soft flow lines and light caustics."""
    flow = periodic_noise(rng, size, (size / 16, size / 3))
    luminance = 0.93 + 0.05 * flow
    return to_image(luminance)


#: Every texture kind, by the name stored in Appearance.texture_kind.
TEXTURES: dict[str, TextureGenerator] = {
    "wood_grain": wood_grain,
    "glaze_speckle": glaze_speckle,
    "brushed_metal": brushed_metal,
    "cast_metal": cast_metal,
    "painted": painted,
    "matte": matte,
    "clear": clear,
}


def make_texture(kind: str, rng: np.random.Generator, size: int = 128) -> np.ndarray:
    """Generate a size x size x 3 uint8 texture of a kind; unknown kinds raise KeyError."""
    try:
        generator = TEXTURES[kind]
    except KeyError:
        raise KeyError(f"unknown texture kind {kind!r}; known: {sorted(TEXTURES)}") from None
    return generator(rng, size)
