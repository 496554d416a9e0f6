"""Image conspicuity maps: intensity, colour opponency, orientation, contrast, entropy, DKL colour.

Each function takes an RGB image (HxWx3 uint8, or float in [0, 1]) and returns a float32
conspicuity map of the same height and width, after Itti's normalisation N(.) (so maps keep the
relative strength N gives them; they are not rescaled to [0, 1]). Symmetry and curvature live in
their own modules.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vamat_attention.core.pyramid import (
    PyramidSpec,
    across_scale_sum,
    centre_surround,
    conspicuity,
    gaussian_pyramid,
    normalise,
    on_off_centre_surround,
    resize_to,
)

#: Gabor orientations of the orientation channel, degrees from the image x axis (bar direction).
ORIENTATIONS_DEG = (0.0, 45.0, 90.0, 135.0)

#: GBVS ``rgb2dkl.m``: cone excitations from linear RGB, and the LMS of the grey background.
DKL_RGB_TO_LMS = np.array([[18.32535, 44.60077, 7.46216],
                           [4.09544, 28.20135, 6.66066],
                           [0.02114, 0.10325, 1.05258]])
DKL_LMS0 = np.array([34.918538957799996, 19.314796676499999, 0.5856108185])
#: GBVS's final scaling of the three DKL channels (luminance, red-green, yellow-blue).
DKL_SCALE = np.array([0.5774, 2.7525, 0.4526])


@dataclass(frozen=True)
class FeatureConfig:
    """Operator sizes of the image features (pixels of the input image unless said otherwise)."""

    pyramid: PyramidSpec = PyramidSpec()
    # Gabor filters, applied at every pyramid level. A 4 px period is the centre of a dyadic
    # level's band (2 to 8 px), as in the oriented pyramid Itti's Gabor pyramids come from
    # (Greenspan et al. 1994); the envelope spans about one period (an octave's bandwidth).
    gabor_size_px: int = 7  # kernel side
    gabor_sigma_px: float = 1.5  # Gaussian envelope standard deviation
    gabor_wavelength_px: float = 4.0  # carrier wavelength
    gabor_aspect: float = 0.5  # envelope aspect ratio (elongated along the bar)
    contrast_window_px: int = 80  # the paper's 80x80 luminance-variance window (GBVS: 0.1 x rows)
    entropy_window_px: int = 9  # the paper's 9x9 entropy neighbourhood
    entropy_median_px: int = 5  # median filter applied first (the paper does not give its size)
    entropy_bins: int = 32  # grey-level bins of the local histogram (81 samples per window)

    def __post_init__(self) -> None:
        if self.gabor_size_px < 3 or self.gabor_size_px % 2 == 0:
            raise ValueError("gabor_size_px must be odd and >= 3")
        if self.contrast_window_px < 2 or self.entropy_window_px < 2:
            raise ValueError("contrast and entropy windows must be >= 2 px")
        if self.entropy_median_px < 1 or self.entropy_median_px % 2 == 0:
            raise ValueError("entropy_median_px must be odd")
        if not 2 <= self.entropy_bins <= 256:
            raise ValueError("entropy_bins must be in [2, 256]")


def to_float_rgb(rgb: np.ndarray) -> np.ndarray:
    """Return the image as float32 RGB in [0, 1]."""
    image = np.asarray(rgb)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"expected an HxWx3 RGB image, got shape {image.shape}")
    if image.dtype == np.uint8:
        return image.astype(np.float32) / 255.0
    return np.clip(image.astype(np.float32), 0.0, 1.0)


def intensity_image(rgb: np.ndarray) -> np.ndarray:
    """Return I = (r + g + b) / 3."""
    return to_float_rgb(rgb).mean(axis=2)


def _pyramid_conspicuity(channel: np.ndarray, config: FeatureConfig, on_off: bool = False) -> np.ndarray:
    pyramid = gaussian_pyramid(channel, config.pyramid.levels)
    maps = (on_off_centre_surround if on_off else centre_surround)(pyramid, config.pyramid)
    return conspicuity(maps, config.pyramid, [p.shape[:2] for p in pyramid], channel.shape[:2])


def intensity_map(rgb: np.ndarray, config: FeatureConfig = FeatureConfig()) -> np.ndarray:
    """Return C_int: on- and off-centre intensity contrasts over the centre-surround pairs."""
    return _pyramid_conspicuity(intensity_image(rgb), config, on_off=True)


def broadly_tuned_colours(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return Itti's R, G, B, Y channels (negative values set to zero).

    r, g, b are first divided by I where I exceeds a tenth of its maximum (zero elsewhere), so that
    hue is decoupled from intensity, as in Itti et al. (1998).
    """
    image = to_float_rgb(rgb)
    intensity = image.mean(axis=2)
    valid = intensity > 0.1 * max(float(intensity.max()), 1e-6)
    scaled = np.where(valid[..., None], image / np.maximum(intensity, 1e-6)[..., None], 0.0)
    r, g, b = scaled[..., 0], scaled[..., 1], scaled[..., 2]
    red = r - (g + b) / 2
    green = g - (r + b) / 2
    blue = b - (r + g) / 2
    yellow = (r + g) / 2 - np.abs(r - g) / 2 - b
    return tuple(np.maximum(c, 0.0).astype(np.float32) for c in (red, green, blue, yellow))


def colour_map(rgb: np.ndarray, config: FeatureConfig = FeatureConfig()) -> np.ndarray:
    """Return C_col from the red/green and blue/yellow double-opponent maps.

    Reading taken: RG(c, s) = |(R - G)(c) - (R - G)(s)| (as Walther's SaliencyToolbox and most
    implementations compute it). Itti's printed |(R - G)(c) (-) (G - R)(s)| adds the two scales,
    which rewards the dominant colour of a uniform background rather than a patch that differs.
    """
    red, green, blue, yellow = broadly_tuned_colours(rgb)
    shape = red.shape[:2]
    total = np.zeros(shape, dtype=np.float32)
    for opponent in (red - green, blue - yellow):
        pyramid = gaussian_pyramid(opponent, config.pyramid.levels)
        working = pyramid[min(config.pyramid.centre_levels)].shape[:2]
        opponency = across_scale_sum(centre_surround(pyramid, config.pyramid), working)
        total += resize_to(normalise(opponency), shape)
    return normalise(total)


def gabor_kernel(angle_deg: float, config: FeatureConfig) -> np.ndarray:
    """Return a zero-mean even Gabor kernel that responds to bars along ``angle_deg``.

    OpenCV's theta is the direction of the carrier (across the stripes), hence the 90 degrees.
    """
    kernel = cv2.getGaborKernel((config.gabor_size_px, config.gabor_size_px), config.gabor_sigma_px,
                                np.deg2rad(angle_deg + 90.0), config.gabor_wavelength_px,
                                config.gabor_aspect, 0.0, ktype=cv2.CV_32F)
    return kernel - kernel.mean()


def orientation_map(rgb: np.ndarray, config: FeatureConfig = FeatureConfig()) -> np.ndarray:
    """Return C_ori: Gabor pyramids at 0/45/90/135 degrees, centre-surround per angle, averaged."""
    intensity = intensity_image(rgb)
    levels = gaussian_pyramid(intensity, config.pyramid.levels)
    working = levels[min(config.pyramid.centre_levels)].shape[:2]
    total = np.zeros(working, dtype=np.float32)
    for angle in ORIENTATIONS_DEG:
        kernel = gabor_kernel(angle, config)
        responses = [np.abs(cv2.filter2D(level, cv2.CV_32F, kernel, borderType=cv2.BORDER_REFLECT))
                     for level in levels]
        total += normalise(across_scale_sum(centre_surround(responses, config.pyramid), working))
    return resize_to(normalise(total / len(ORIENTATIONS_DEG)), intensity.shape[:2])


def contrast_map(rgb: np.ndarray, config: FeatureConfig = FeatureConfig()) -> np.ndarray:
    """Return C_con: the local luminance standard deviation in a square window (Harel et al.).

    The variance comes from box filters of I and I^2; the window is clipped to the image size and
    made odd (the paper's 80 px becomes 81), so that it is centred on its pixel and the map of a
    mirrored image is the mirrored map.
    """
    intensity = intensity_image(rgb)
    side = int(min(config.contrast_window_px, *intensity.shape[:2])) | 1
    window = (side, side)
    mean = cv2.boxFilter(intensity, cv2.CV_32F, window, borderType=cv2.BORDER_REFLECT)
    mean_sq = cv2.boxFilter(intensity * intensity, cv2.CV_32F, window, borderType=cv2.BORDER_REFLECT)
    return normalise(np.sqrt(np.maximum(mean_sq - mean * mean, 0.0)))


def local_entropy(grey: np.ndarray, window_px: int, bins: int) -> np.ndarray:
    """Return the Shannon entropy (bits) of the grey-level histogram in a window around each pixel."""
    levels = np.minimum((np.asarray(grey, dtype=np.float32) * bins).astype(np.int32), bins - 1)
    entropy = np.zeros(levels.shape, dtype=np.float32)
    for level in range(bins):
        p = cv2.boxFilter((levels == level).astype(np.float32), cv2.CV_32F, (window_px, window_px),
                          borderType=cv2.BORDER_REFLECT)
        entropy -= p * np.log2(np.maximum(p, 1e-12))
    return entropy


def entropy_map(rgb: np.ndarray, config: FeatureConfig = FeatureConfig()) -> np.ndarray:
    """Return C_ent: centre-surround of the 9x9 local entropy of a median-filtered grey image."""
    grey = np.round(intensity_image(rgb) * 255.0).astype(np.uint8)
    filtered = cv2.medianBlur(grey, config.entropy_median_px).astype(np.float32) / 256.0
    entropy = local_entropy(filtered, config.entropy_window_px, config.entropy_bins)
    return _pyramid_conspicuity(entropy, config)


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """Undo the sRGB gamma (the stand-in for GBVS's measured 256-entry monitor table)."""
    c = to_float_rgb(rgb).astype(np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def rgb_to_dkl(rgb: np.ndarray) -> np.ndarray:
    """Convert RGB to the DKL space of GBVS ``rgb2dkl.m``: (luminance, red-green, yellow-blue)."""
    lms = srgb_to_linear(rgb) @ DKL_RGB_TO_LMS.T - DKL_LMS0
    l0, m0, s0 = DKL_LMS0
    fac = 1.0 / (l0 + m0)
    long_, medium, short = lms[..., 0], lms[..., 1], lms[..., 2]
    norm = np.sqrt(l0**2 + m0**2)
    dkl = np.stack([np.sqrt(3.0) * fac * (long_ + medium),
                    fac * (norm / l0 * long_ - norm / m0 * medium),
                    fac * (-long_ - medium + (l0 + m0) / s0 * short)], axis=-1)
    return (dkl * DKL_SCALE).astype(np.float32)


def dkl_map(rgb: np.ndarray, config: FeatureConfig = FeatureConfig()) -> np.ndarray:
    """Return C_DKL: each DKL channel through the pyramid and centre-surround path, summed, N(.)."""
    dkl = rgb_to_dkl(rgb)
    total = sum(_pyramid_conspicuity(np.ascontiguousarray(dkl[..., k]), config) for k in range(3))
    return normalise(total)
