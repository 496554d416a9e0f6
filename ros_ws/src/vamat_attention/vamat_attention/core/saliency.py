"""The eight conspicuity maps of a view and their combination into the saliency map (seed eq. 1)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from vamat_attention.core import feature_maps
from vamat_attention.core.feature_maps import FeatureConfig
from vamat_attention.core.pyramid import normalise
from vamat_attention.core.symmetry import SymmetryConfig, symmetry_map

#: The conspicuity maps in the order of the paper's section 3.2.1.
FEATURE_NAMES = ("intensity", "colour", "orientation", "contrast", "curvature", "entropy", "dkl", "symmetry")


@dataclass(frozen=True)
class SaliencyConfig:
    """Operator settings of the image features."""

    features: FeatureConfig = field(default_factory=FeatureConfig)
    symmetry: SymmetryConfig = field(default_factory=SymmetryConfig)


def conspicuity_maps(rgb: np.ndarray, curvature: np.ndarray,
                     config: SaliencyConfig = SaliencyConfig()) -> dict[str, np.ndarray]:
    """Return the eight conspicuity maps of one view, keyed by FEATURE_NAMES, at the image size.

    ``curvature`` is the view's curvature saliency (mesh saliency rendered into the view, or the
    depth-image operator); it goes through N(.) like the other features.
    """
    shape = np.asarray(rgb).shape[:2]
    if np.asarray(curvature).shape != shape:
        raise ValueError(f"curvature map {np.asarray(curvature).shape} does not match image {shape}")
    f = config.features
    return {
        "intensity": feature_maps.intensity_map(rgb, f),
        "colour": feature_maps.colour_map(rgb, f),
        "orientation": feature_maps.orientation_map(rgb, f),
        "contrast": feature_maps.contrast_map(rgb, f),
        "curvature": normalise(np.asarray(curvature, dtype=np.float32)),
        "entropy": feature_maps.entropy_map(rgb, f),
        "dkl": feature_maps.dkl_map(rgb, f),
        "symmetry": symmetry_map(rgb, config.symmetry),
    }


def combine(maps: Mapping[str, np.ndarray], weights: Mapping[str, float]) -> np.ndarray:
    """Return S = sum_k w_k C_k / sum_k w_k over the maps named in ``weights`` (equation 1)."""
    total_weight = float(sum(weights.values()))
    if total_weight <= 0:
        raise ValueError("the feature weights must have a positive sum")
    first = next(iter(maps.values()))
    combined = np.zeros(first.shape, dtype=np.float64)
    for name, weight in weights.items():
        combined += float(weight) * maps[name]
    return (combined / total_weight).astype(np.float32)
