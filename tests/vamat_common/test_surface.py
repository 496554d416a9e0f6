"""The surface convention the planners and the sensors share: the face a contact goes into."""

import numpy as np
import pytest
import trimesh

from vamat_common.surface import SurfaceError, accepted_approaches, surface_contact

BOX = trimesh.creation.box([0.1, 0.1, 0.1])


def test_a_point_on_a_face_takes_that_face_normal() -> None:
    contact = surface_contact(BOX, [0.01, 0.02, 0.05], [0.0, 0.0, -1.0], 1e-3)
    np.testing.assert_allclose(contact.normal, [0, 0, 1])
    np.testing.assert_allclose(contact.point_m, [0.01, 0.02, 0.05])
    assert contact.distance_m == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("direction", [[0, 0, -1], [-1, 0, 0], [-1, 0, -1]])
def test_on_an_edge_any_direction_into_one_of_its_faces_is_accepted(direction: list[float]) -> None:
    contact = surface_contact(BOX, [0.05, 0.0, 0.05], direction, 1e-3)
    assert float(contact.normal @ np.asarray(direction, dtype=float)) < 0


def test_on_an_edge_a_direction_out_of_both_faces_is_refused() -> None:
    with pytest.raises(SurfaceError, match="direction points away from the surface"):
        surface_contact(BOX, [0.05, 0.0, 0.05], [0.0, 0.0, 1.0], 1e-3)


def test_a_point_off_the_surface_is_refused_with_its_distance() -> None:
    with pytest.raises(SurfaceError, match=r"point is 2.00 mm from the surface \(tolerance 1.00 mm\)"):
        surface_contact(BOX, [0.0, 0.0, 0.048], None, 1e-3)
    with pytest.raises(SurfaceError, match="outside the object's bounding box"):
        surface_contact(BOX, [0.0, 0.0, 1e9], None, 1e-3)


def test_a_point_on_coincident_faces_is_judged_by_the_face_it_goes_into() -> None:
    # Two boxes touching face to face: at x = 0.05 one face points +x and the other -x.
    pair = trimesh.util.concatenate([BOX, BOX.copy().apply_translation([0.1, 0, 0])])
    for direction in ([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]):
        contact = surface_contact(pair, [0.05, 0.01, 0.01], direction, 1e-3)
        np.testing.assert_allclose(contact.normal, -np.asarray(direction))


def test_the_mask_marks_what_a_sensor_would_refuse() -> None:
    points = np.array([[0.0, 0.0, 0.05], [0.0, 0.0, 0.05], [0.0, 0.0, 0.2]])
    directions = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    np.testing.assert_array_equal(accepted_approaches(BOX, points, directions, 1e-3), [True, False, False])
