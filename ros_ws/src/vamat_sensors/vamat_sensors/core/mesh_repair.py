"""Make an external mesh one closed, outward-oriented solid, or say exactly what stops it.

Every sampler and sensor assumes one surface (vamat_common.surface): a closed, consistently
wound mesh with positive volume, whose face normals point out, with no faces inside the object.
Meshes people bring are rarely that: scans have holes, CAD exports split vertices at seams and
flip faces, and the convex decompositions physics engines ship (pybullet_data's random_urdfs)
are dozens of closed pieces that overlap, share edges (non-manifold) and touch face to face
(coincident faces with opposite normals). The repair, cheapest first:

1. drop faces with NaN or infinite vertices; merge duplicate vertices; drop degenerate and
   duplicate faces;
2. split into bodies and close each (fill small holes, fan-fill larger ones, stitch), fixing its
   winding and orientation; bodies that stay open or enclose no volume are dropped;
3. unite the bodies (manifold3d), each grown by a hair (``GLUE_SHARE`` of the object's size) so
   that pieces which only touch fuse into one solid instead of facing each other across a gap;
4. where that fails, a voxel remesh at ``REMESH_DIVISIONS`` voxels across the object: closed,
   but smoothed at the voxel scale, so the change of surface area is reported and bounded.

Every step that changes the mesh leaves a note for ``SceneObject.repairs``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import ndimage
from skimage.measure import marching_cubes

#: Bump when a change to the repair changes what it makes of a mesh: cached repairs are redone.
REPAIR_VERSION = 1
#: Holes may be filled up to this share of the surface: beyond it the object is not the one meant.
MAX_FILLED_SHARE = 0.2
#: Bodies that cannot be closed may be dropped up to this share of the surface (stray triangles).
MAX_DROPPED_SHARE = 0.05
#: How far each body grows before the union, as a share of the longest extent (0.1 mm on 1 m).
GLUE_SHARE = 1e-4
#: Voxels across the longest extent of the last-resort remesh.
REMESH_DIVISIONS = 64
#: Gaussian smoothing of the remesh's signed distance, voxels: removes the voxel staircase.
REMESH_SMOOTHING_VOXELS = 0.7
#: The remesh may change the surface area by at most this share (a hole sealed twice over is more).
MAX_REMESH_AREA_CHANGE = 0.3


class MeshRepairError(ValueError):
    """A mesh cannot be made a closed solid; the message names what is wrong."""


@dataclass(frozen=True)
class MeshDefects:
    """What keeps a mesh from being a closed solid, counted on its cleaned form."""

    open_edges: int  # edges of one face: the rims of holes
    non_manifold_edges: int  # edges of three or more faces: pieces sharing an edge
    bodies: int  # connected pieces
    winding_consistent: bool

    def __str__(self) -> str:
        winding = "consistent" if self.winding_consistent else "inconsistent"
        return (f"{self.open_edges} open edges, {self.non_manifold_edges} non-manifold edges, "
                f"{self.bodies} {'body' if self.bodies == 1 else 'bodies'}, winding {winding}")


def mesh_defects(mesh: trimesh.Trimesh) -> MeshDefects:
    """Count the defects that keep ``mesh`` from being a volume (trimesh's ``is_volume``)."""
    _, uses = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    bodies = len(trimesh.graph.connected_components(mesh.face_adjacency, nodes=np.arange(len(mesh.faces)),
                                                    min_len=1))
    return MeshDefects(open_edges=int((uses == 1).sum()), non_manifold_edges=int((uses > 2).sum()),
                       bodies=bodies, winding_consistent=bool(mesh.is_winding_consistent))


def repair_mesh(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Return ``mesh`` as one closed, outward solid and the notes of what was done to it.

    Raises MeshRepairError naming the defects when no step makes it a solid.
    """
    with np.errstate(divide="ignore", invalid="ignore"):  # trimesh's mass properties of flat pieces
        return _repaired(mesh)


def _repaired(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    cleaned, notes = _cleaned(mesh)
    defects = mesh_defects(cleaned)
    if cleaned.is_volume and defects.bodies == 1:
        return cleaned, tuple(notes)
    area = float(cleaned.area)
    bodies, filled_area, dropped = _closed_bodies(cleaned)
    if not bodies:
        reason = "no part of it can be closed"
    elif filled_area > MAX_FILLED_SHARE * area:
        reason = f"filling its holes would add {100 * filled_area / area:.0f} % to the surface"
    else:
        solid = bodies[0] if len(bodies) == 1 else _united(bodies, cleaned.extents.max())
        lost_area = _area_outside(dropped, solid) if solid is not None else 0.0
        if solid is None or not solid.is_volume:
            reason = "uniting its bodies gave no solid"
        elif lost_area > MAX_DROPPED_SHARE * area:
            reason = f"{100 * lost_area / area:.0f} % of the surface is in parts that cannot be closed"
        else:
            return solid, (*notes, *_closing_notes(defects, bodies, solid, filled_area, lost_area, area))
    remeshed, pitch = voxel_remesh(cleaned)
    if remeshed is not None and abs(remeshed.area / area - 1.0) <= MAX_REMESH_AREA_CHANGE:
        volume = (f"volume {_change(remeshed.volume, cleaned.volume)}" if cleaned.is_watertight
                  else f"volume {remeshed.volume:.3g} cubic file units (the input enclosed none)")
        notes.append(f"remeshed on {pitch * 1e3:.3g} mm voxels ({defects}; {reason}): {volume}, "
                     f"surface {_change(remeshed.area, area)}, {len(remeshed.faces)} faces")
        return remeshed, tuple(notes)
    outcome = ("gave no solid" if remeshed is None
               else f"would change the surface by {_change(remeshed.area, area)}")
    raise MeshRepairError(f"cannot be made a closed solid: {defects}; {reason}; "
                          f"a voxel remesh at {pitch * 1e3:.3g} mm {outcome}")


def _cleaned(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, list[str]]:
    """Finite vertices, merged seams, no degenerate or duplicate faces (file normals and UVs dropped)."""
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise MeshRepairError("the file holds no triangles")
    finite = np.isfinite(vertices).all(axis=1)
    if not finite[faces].all(axis=1).any():
        raise MeshRepairError(f"every face has a NaN or infinite vertex ({int((~finite).sum())} of "
                              f"{len(vertices)} vertices)")
    notes = []
    kept = finite[faces].all(axis=1)
    if not kept.all():
        notes.append(f"dropped {int((~kept).sum())} faces with NaN or infinite vertices")
    cleaned = trimesh.Trimesh(vertices=vertices, faces=faces[kept], process=False)
    was_watertight = cleaned.is_watertight
    cleaned.merge_vertices(merge_tex=True, merge_norm=True)
    cleaned.update_faces(cleaned.nondegenerate_faces() & cleaned.unique_faces())
    cleaned.remove_unreferenced_vertices()
    if len(cleaned.faces) == 0:
        raise MeshRepairError("every face has zero area")
    if not was_watertight and cleaned.is_watertight:
        notes.append("merged duplicate vertices (texture/normal seams)")
    notes += _oriented(cleaned)
    return cleaned, notes


def _oriented(body: trimesh.Trimesh) -> list[str]:
    """Make a body's winding consistent and its normals point out; return what was changed."""
    notes = []
    if not body.is_winding_consistent:
        trimesh.repair.fix_winding(body)
        notes.append("made face winding consistent")
    if body.is_watertight and body.volume < 0:
        body.invert()
        notes.append("flipped inward-facing normals")
    return notes


def _closed_bodies(mesh: trimesh.Trimesh) -> tuple[list[trimesh.Trimesh], float, list[trimesh.Trimesh]]:
    """Close every body of ``mesh``; return the closed ones, the area filled in and the bodies left open."""
    closed, filled, dropped = [], 0.0, []
    for body in mesh.split(only_watertight=False):
        before = float(body.area)
        solid = _closed(body.copy())
        if solid is None:
            dropped.append(body)
            continue
        filled += float(solid.area) - before
        closed.append(solid)
    return closed, filled, dropped


def _area_outside(pieces: list[trimesh.Trimesh], solid: trimesh.Trimesh) -> float:
    """Area of the faces of ``pieces`` not inside ``solid``: walls between bodies are inside, strays not."""
    if not pieces:
        return 0.0
    faces = trimesh.util.concatenate(pieces)
    return float(faces.area_faces[~solid.contains(faces.triangles_center)].sum())


def _closed(body: trimesh.Trimesh) -> trimesh.Trimesh | None:
    """Close one body's holes (small ones, then a fan, then a stitch); None if it stays open or flat."""
    if not body.is_watertight:
        trimesh.repair.fill_holes(body)  # holes of three and four edges
    if not body.is_watertight:
        trimesh.repair.fill_holes(body, use_fan=True)
    if not body.is_watertight:
        try:
            fan, inserted = trimesh.repair.stitch(body, insert_vertices=True)
        except (ValueError, IndexError):  # a boundary the stitch cannot follow
            return None
        body = trimesh.Trimesh(np.vstack([body.vertices, np.reshape(inserted, (-1, 3))]),
                               np.vstack([body.faces, np.reshape(fan, (-1, 3))]))
    _oriented(body)
    return body if body.is_volume else None


def _united(bodies: list[trimesh.Trimesh], size_m: float) -> trimesh.Trimesh | None:
    """Grow each body by a hair along its vertex normals and unite them into one manifold."""
    grow = GLUE_SHARE * size_m
    grown = [trimesh.Trimesh(b.vertices + grow * b.vertex_normals, b.faces, process=False) for b in bodies]
    try:
        united = trimesh.boolean.union(grown, engine="manifold")
    except (ValueError, RuntimeError):
        return None
    return united if len(united.faces) else None  # as manifold3d made it: merging vertices can break it


def voxel_remesh(mesh: trimesh.Trimesh,
                 divisions: int = REMESH_DIVISIONS) -> tuple[trimesh.Trimesh | None, float]:
    """Rebuild ``mesh`` as the boundary of its voxelised, closed and filled volume; return it and the pitch.

    The voxels the surface passes through are closed by one voxel (sealing gaps and holes
    narrower than about two voxels) and the inside filled; the new surface is the level of the
    solid's signed distance, smoothed a little, through the centres of its outer voxels (marching
    cubes): on a sphere at 64 voxels across, volume -0.9 % and surface 0.0 %.
    """
    pitch = float(mesh.extents.max()) / divisions
    voxels = mesh.voxelized(pitch)
    occupied = np.pad(voxels.matrix, 2)
    closed = ndimage.binary_closing(occupied, ndimage.generate_binary_structure(3, 1))
    solid = ndimage.binary_fill_holes(closed)
    if not solid.any():
        return None, pitch
    # signed distance in voxels, negative inside
    signed = ndimage.distance_transform_edt(~solid) - ndimage.distance_transform_edt(solid)
    smooth = ndimage.gaussian_filter(signed, REMESH_SMOOTHING_VOXELS)
    if smooth.min() >= -1.0:  # thinner than two voxels everywhere: nothing is left inside
        return None, pitch
    vertices, faces, _, _ = marching_cubes(smooth, level=-1.0, spacing=(pitch,) * 3,
                                           gradient_direction="ascent")
    origin = voxels.transform[:3, 3] - 2 * pitch  # the centre of voxel (0, 0, 0) of the padded grid
    remeshed = trimesh.Trimesh(vertices + origin, faces)
    _oriented(remeshed)
    return (remeshed if remeshed.is_volume else None), pitch


def _closing_notes(defects: MeshDefects, bodies: list[trimesh.Trimesh], solid: trimesh.Trimesh,
                   filled_area: float, lost_area: float, area: float) -> list[str]:
    """What closing and uniting the bodies changed, for ``SceneObject.repairs``."""
    notes = []
    if filled_area > 0:
        notes.append(f"filled holes ({defects.open_edges} open edges, {_share(filled_area, area)} of the "
                     "surface added)")
    if lost_area > 0:
        notes.append(f"dropped parts that enclose no volume ({_share(lost_area, area)} of the surface)")
    if len(bodies) > 1:
        parts = mesh_defects(solid).bodies
        notes.append(f"united {len(bodies)} bodies into {'one solid' if parts == 1 else f'{parts} parts'} "
                     f"(volume {_change(solid.volume, sum(b.volume for b in bodies))}, "
                     f"surface {_change(solid.area, sum(b.area for b in bodies))})")
    return notes


def _share(value: float, reference: float) -> str:
    return f"{100 * value / reference:.2g} %"


def _change(value: float, reference: float) -> str:
    return f"{100 * (value / reference - 1):+.2g} %"
