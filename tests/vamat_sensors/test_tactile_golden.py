"""Golden image of the tactile simulator: a box's edge pressed with 4 N (tests/data/tactile_golden.md)."""

import os
from pathlib import Path

import cv2
import numpy as np
import trimesh

from vamat_sensors.core.scene_object import SurfaceTexture
from vamat_sensors.core.tactile import TactileSensor

GOLDEN = Path(__file__).resolve().parent.parent / "data" / "tactile_golden_box_edge.png"
#: Set to 1 to rewrite the golden file from the current simulator (then look at it and say why).
UPDATE = os.environ.get("VAMAT_UPDATE_GOLDEN") == "1"


def render_golden() -> np.ndarray:
    box = trimesh.creation.box((0.10, 0.08, 0.06))
    grain = SurfaceTexture("grain", 12e-6, 1.0e-3, 0.85, 11)
    reading = TactileSensor().probe(box, grain, np.array([0.01, 0.04, 0.03]), np.array([0.0, -1.0, -1.0]),
                                    4.0, seed=42)
    return reading.image


def test_edge_matches_the_golden_image() -> None:
    image = render_golden()
    if UPDATE:
        cv2.imwrite(str(GOLDEN), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    golden = cv2.cvtColor(cv2.imread(str(GOLDEN), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    assert golden.shape == image.shape
    difference = np.abs(golden.astype(int) - image)
    # Float rounding may differ across CPUs and library builds by a level here and there, no more.
    assert np.mean(difference <= 1) > 0.99 and difference.max() <= 8, (
        f"tactile image drifted from {GOLDEN.name}: mean {difference.mean():.2f}, max {difference.max()}")
