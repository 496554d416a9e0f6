"""Mesh repair: the defects real meshes have, made here, are repaired into one solid or named."""

import numpy as np
import pytest
import trimesh

from vamat_sensors.core.mesh_repair import MeshRepairError, mesh_defects, repair_mesh


def raw(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The mesh as a file would give it: nothing merged or fixed."""
    return trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)


def joined(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    return raw(trimesh.util.concatenate(meshes))


def box_at(x: float, y: float = 0.0, z: float = 0.0, size: float = 1.0) -> trimesh.Trimesh:
    return trimesh.creation.box([size] * 3, transform=trimesh.transformations.translation_matrix([x, y, z]))


def faces_point_out(mesh: trimesh.Trimesh) -> bool:
    """Each face's normal leads out of the solid: a step along it from the face centre is outside."""
    scale = 1e-3 * mesh.extents.max()
    outside = mesh.triangles_center + scale * mesh.face_normals
    return not mesh.contains(outside).any()


def test_a_clean_solid_is_left_as_it_is() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=2)
    repaired, notes = repair_mesh(raw(sphere))
    assert notes == ()
    np.testing.assert_array_equal(repaired.faces, sphere.faces)


def test_a_scan_hole_of_many_edges_is_filled() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3)
    cap = np.flatnonzero(sphere.triangles_center[:, 2] > 0.97)  # a disc of faces at the pole
    holed = raw(sphere.submesh([np.setdiff1d(np.arange(len(sphere.faces)), cap)], append=True))
    assert mesh_defects(holed).open_edges > 4  # more than trimesh's plain fill_holes closes
    repaired, notes = repair_mesh(holed)
    assert repaired.is_volume and faces_point_out(repaired)
    assert any(note.startswith("filled holes") for note in notes)
    assert repaired.volume == pytest.approx(sphere.volume, rel=0.01)


def test_flipped_faces_are_turned_to_point_out() -> None:
    box = trimesh.creation.box()
    faces = box.faces.copy()
    faces[::3] = faces[::3, ::-1]
    repaired, notes = repair_mesh(raw(trimesh.Trimesh(box.vertices, faces, process=False)))
    assert "made face winding consistent" in notes
    assert repaired.is_volume and faces_point_out(repaired)


def test_an_inside_out_mesh_is_inverted() -> None:
    box = trimesh.creation.box()
    repaired, notes = repair_mesh(raw(trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)))
    assert "flipped inward-facing normals" in notes and repaired.volume > 0


def test_overlapping_bodies_become_one_solid_of_their_union() -> None:
    mesh = joined(box_at(0.0), box_at(0.5))  # two closed bodies, overlapping by half
    assert mesh.is_volume and mesh.volume == pytest.approx(2.0)  # "a volume" that counts the overlap twice
    repaired, notes = repair_mesh(mesh)
    assert mesh_defects(repaired).bodies == 1
    assert repaired.volume == pytest.approx(1.5, rel=0.002)
    assert any(note.startswith("united 2 bodies into one solid") for note in notes)


def test_bodies_touching_face_to_face_leave_no_inner_faces() -> None:
    mesh = joined(box_at(0.0), box_at(1.0))  # coincident faces with opposite normals at x = 0.5
    repaired, _ = repair_mesh(mesh)
    assert mesh_defects(repaired).bodies == 1 and faces_point_out(repaired)
    assert repaired.area == pytest.approx(10.0, rel=0.002)  # the outside of a 2 x 1 x 1 box only
    across_x = np.abs(repaired.face_normals[:, 0]) > 0.9
    np.testing.assert_allclose(np.abs(repaired.triangles_center[across_x, 0] - 0.5), 1.0, atol=0.01)


def test_pieces_sharing_an_edge_are_not_refused_for_non_manifold_edges() -> None:
    mesh = joined(box_at(0.0), box_at(1.0, 1.0), box_at(1.0, 0.0, 1.0))  # three cubes meeting at edges
    mesh.merge_vertices()
    assert mesh_defects(mesh).non_manifold_edges > 0 and not mesh.is_watertight
    repaired, _ = repair_mesh(mesh)
    assert repaired.is_volume and repaired.volume == pytest.approx(3.0, rel=0.01)


def test_stray_triangles_are_dropped() -> None:
    stray = trimesh.Trimesh([[3, 3, 3], [3.01, 3, 3], [3, 3.01, 3]], [[0, 1, 2]])
    repaired, notes = repair_mesh(joined(box_at(0.0), stray))
    assert mesh_defects(repaired).bodies == 1 and repaired.volume == pytest.approx(1.0, rel=0.002)
    assert any(note.startswith("dropped parts that enclose no volume") for note in notes)


def test_a_triangle_soup_is_remeshed_with_its_change_of_surface() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3)
    rng = np.random.default_rng(0)
    corners = sphere.triangles.reshape(-1, 3) + rng.normal(0, 1e-4, (3 * len(sphere.faces), 3))
    soup = trimesh.Trimesh(corners, np.arange(len(corners)).reshape(-1, 3), process=False)  # no shared vertex
    repaired, notes = repair_mesh(soup)
    assert repaired.is_volume and faces_point_out(repaired)
    assert repaired.volume == pytest.approx(sphere.volume, rel=0.1)
    assert len(notes) == 1 and notes[0].startswith("remeshed on")
    assert "(the input enclosed none)" in notes[0] and "surface" in notes[0]


def test_a_mesh_missing_a_large_part_is_refused_with_its_defects() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3)
    bowl = raw(sphere.submesh([np.flatnonzero(sphere.triangles_center[:, 2] < 0.3)], append=True))
    defects = r"\d+ open edges, 0 non-manifold edges, 1 body, winding consistent"  # the bowl's rim
    with pytest.raises(MeshRepairError, match=rf"closed solid: {defects}; filling its holes would add"):
        repair_mesh(bowl)


@pytest.mark.parametrize(("vertices", "faces", "message"), [
    (np.full((3, 3), np.nan), [[0, 1, 2]], "every face has a NaN or infinite vertex"),
    (np.zeros((3, 3)), [[0, 1, 2]], "every face has zero area"),
    (np.zeros((0, 3)), np.zeros((0, 3), dtype=int), "holds no triangles"),
])
def test_meshes_with_nothing_to_repair_are_refused(vertices, faces, message: str) -> None:
    with pytest.raises(MeshRepairError, match=message):
        repair_mesh(trimesh.Trimesh(vertices, faces, process=False))


def test_faces_with_nan_vertices_are_dropped_and_the_rest_repaired() -> None:
    box = trimesh.creation.box()
    vertices = np.vstack([box.vertices, [[np.nan] * 3]])
    faces = np.vstack([box.faces, [[0, 1, len(box.vertices)]]])
    repaired, notes = repair_mesh(trimesh.Trimesh(vertices, faces, process=False))
    assert "dropped 1 faces with NaN or infinite vertices" in notes and repaired.is_volume
