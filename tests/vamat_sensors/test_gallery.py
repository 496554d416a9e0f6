"""scripts/gallery.py: framing of the views and the layout of the contact sheet."""

import sys
from pathlib import Path

import numpy as np
import pytest
from camera_test_objects import make_object

from vamat_sensors.core.camera_model import validate_camera_pose
from vamat_sensors.core.renderer import Renderer, RendererConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import gallery  # noqa: E402  (a script, importable once scripts/ is on the path)


@pytest.mark.parametrize("views", [1, 3, 4])
def test_views_frame_the_bounding_sphere(views: int) -> None:
    poses = gallery.gallery_poses(0.05, views, vertical_fov_deg=45.0)
    assert len(poses) == views
    for pose in poses:
        validate_camera_pose(pose, 0.05)
        distance = np.linalg.norm(pose[:3, 3])
        assert np.degrees(np.arcsin(0.05 / distance)) < 22.5  # the sphere fits the field of view


def test_contact_sheet_lays_out_labelled_views() -> None:
    objects = [make_object(shape, seed) for seed, shape in enumerate(["box", "sphere", "cup"])]
    with Renderer(RendererConfig(width=64, height=64)) as renderer:
        sheet = gallery.contact_sheet(objects, renderer, views=2, columns=2, seed=0, vertical_fov_deg=45.0)
        again = gallery.contact_sheet(objects, renderer, views=2, columns=2, seed=0, vertical_fov_deg=45.0)
    cell_h, cell_w = 64 + gallery.LABEL_HEIGHT_PX, 2 * 64
    assert sheet.shape == (2 * cell_h, 2 * cell_w, 3) and sheet.dtype == np.uint8
    assert sheet.tobytes() == again.tobytes()
    for index in range(3):  # every object is visible and labelled; the fourth cell stays blank
        top, left = (index // 2) * cell_h, (index % 2) * cell_w
        views = sheet[top + 1:top + 64, left + 1:left + cell_w]
        text = sheet[top + 64:top + cell_h, left + 1:left + cell_w]
        assert (views.min(axis=-1) < 200).mean() > 0.05
        assert (text < 128).any()
    assert np.all(sheet[cell_h + 1:, cell_w + 1:] == 255)
