"""scripts/gallery.py: framing of the views, the layout of the contact sheet and of the finish sheet."""

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from camera_test_objects import make_object

from vamat_sensors.core.camera_model import validate_camera_pose
from vamat_sensors.core.renderer import Renderer, RendererConfig
from vamat_sensors.core.tactile import TactileSensor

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


def test_finish_sheet_has_a_row_per_finish_and_the_rough_one_shows_detail() -> None:
    sensor = TactileSensor()
    sheet, visibility = gallery.finish_sheet(sensor, ["glaze", "cast"], [2.0, 8.0], seed=0)
    again, _ = gallery.finish_sheet(sensor, ["glaze", "cast"], [2.0, 8.0], seed=0)
    assert sheet.shape == (gallery.LABEL_HEIGHT_PX + 2 * 160, gallery.FINISH_LABEL_WIDTH_PX + 4 * 120, 3)
    assert sheet.tobytes() == again.tobytes()

    def detail(row: int, column: int) -> float:  # fine detail in the middle of one press
        top = gallery.LABEL_HEIGHT_PX + 160 * row
        left = gallery.FINISH_LABEL_WIDTH_PX + 120 * column
        tile = sheet[top + 50:top + 110, left + 30:left + 90].astype(np.float32)
        return float((tile - cv2.GaussianBlur(tile, (0, 0), 2.0)).std())

    assert detail(1, 1) > 1.2 * detail(0, 1)  # cast iron against glaze, flat face at 8 N
    shown = {(v["finish"], v["place"], v["force_n"]): v["relief_to_noise"] for v in visibility}
    assert len(shown) == 8 and shown["glaze", "flat", 8.0] < 0.05 < 0.3 < shown["cast", "flat", 8.0]
