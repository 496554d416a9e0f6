"""Voxelise a watertight mesh at metric scale for the hexahedral FEM, with solid fractions.

Why not ``mesh.voxelized(pitch).fill()``: trimesh's surface voxels sit on multiples of the pitch
and include every voxel the surface touches, which makes a 0.2 m bar 0.21 m long and its bending
frequency 10 % low, and thin walls a whole voxel thick. Here the grid is fitted to the bounding
box, every voxel the solid reaches is kept with its measured solid fraction, and only the largest
face-connected part is kept, so the solid has exactly six rigid-body modes.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.ndimage
import trimesh

from vamat_sensors.core import hex_fem

LOG = logging.getLogger(__name__)

#: Sub-samples per axis that measure the solid fraction of voxels crossed by the surface.
SUBSAMPLES = 4
#: A grid whose solid volume is further than this from the mesh's (relative) is refined: walls
#: thinner than a voxel are measured coarsely. Up to MAX_REFINEMENT times the asked resolution.
VOLUME_TOLERANCE = 0.1
MAX_REFINEMENT = 4


class ModalAnalysisError(RuntimeError):
    """The object cannot be analysed (not watertight, too few voxels, eigen-solve failure)."""


@dataclass(frozen=True)
class VoxelGrid:
    """Solid voxels of an object: voxel (i, j, k) spans origin + pitch * [i, i+1] x [j, j+1] x [k, k+1]."""

    origin_m: np.ndarray  # (3,) position of grid node (0, 0, 0) in the object frame, m
    resolution: int  # voxels along the longest extent (choose_grid may change the asked one)
    pitch_m: float  # voxel edge length, m
    voxel_ijk: np.ndarray  # (n_voxels, 3) int32 indices of the solid voxels
    solid_fraction: np.ndarray  # (n_voxels,) share of each voxel's volume inside the mesh, (0, 1]


def voxelize(mesh: trimesh.Trimesh, resolution: int) -> VoxelGrid:
    """Voxelise a watertight mesh with ``resolution`` voxels along its longest extent.

    Voxels the surface does not cross are wholly inside or outside (one centre test each); the
    crossed ones get their solid fraction from 4x4x4 sub-samples and are kept if any is inside,
    so walls down to a quarter of the pitch stay connected.
    """
    if resolution < 2:
        raise ModalAnalysisError(f"resolution must be at least 2, got {resolution}")
    if not mesh.is_watertight:
        raise ModalAnalysisError("the mesh is not watertight; modal analysis needs a closed solid")
    lower, upper = np.asarray(mesh.bounds, dtype=np.float64)
    extent = upper - lower
    pitch = float(extent.max()) / resolution
    dims = np.maximum(np.ceil(extent / pitch - 1e-6).astype(int), 1)
    origin = (lower + upper) / 2.0 - dims * pitch / 2.0  # centred: symmetric shapes stay symmetric
    fraction = np.zeros(dims)
    ijk = np.stack(np.meshgrid(*(np.arange(n) for n in dims), indexing="ij"), axis=-1).reshape(-1, 3)
    fraction[tuple(ijk.T)] = mesh.contains(origin + pitch * (ijk + 0.5))
    points = surface_points(mesh, pitch / SUBSAMPLES)
    crossed = np.unique(np.clip(np.floor((points - origin) / pitch).astype(int), 0, dims - 1), axis=0)
    steps = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES
    offsets = np.stack(np.meshgrid(steps, steps, steps, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = mesh.contains((origin + pitch * (crossed[:, None, :] + offsets)).reshape(-1, 3))
    fraction[tuple(crossed.T)] = inside.reshape(len(crossed), -1).mean(axis=1)
    labels, count = scipy.ndimage.label(fraction > 0)  # 6-connectivity: voxels must share a face
    if count == 0:
        raise ModalAnalysisError(f"no solid voxel at resolution {resolution}; the object is too thin")
    sizes = np.bincount(labels.ravel())[1:]
    keep = labels == (int(np.argmax(sizes)) + 1)
    if count > 1:
        LOG.warning("voxelisation split the object into %d parts; kept the largest (%d of %d voxels)",
                    count, int(sizes.max()), int(sizes.sum()))
    voxel_ijk = np.argwhere(keep).astype(np.int32)
    return VoxelGrid(origin_m=origin, resolution=int(resolution), pitch_m=pitch, voxel_ijk=voxel_ijk,
                     solid_fraction=fraction[tuple(voxel_ijk.T)])


def surface_points(mesh: trimesh.Trimesh, spacing_m: float) -> np.ndarray:
    """Return points covering the surface about ``spacing_m`` apart: vertices, centres and samples.

    Samples are drawn by area (seeded, so voxelisation is deterministic): four per spacing^2,
    which a lattice over long thin triangles (a fork's) would exceed a hundredfold.
    """
    count = int(np.ceil(4.0 * float(mesh.area) / spacing_m**2))
    samples, _ = trimesh.sample.sample_surface(mesh, count, seed=0)
    return np.concatenate([mesh.vertices, mesh.triangles_center, samples])


def choose_grid(mesh: trimesh.Trimesh, resolution: int, max_dofs: int = 0) -> VoxelGrid:
    """Voxelise at ``resolution``, refined for thin objects and coarsened for bulky ones.

    A grid whose volume misses the solid's by more than VOLUME_TOLERANCE (a fork thinner than a
    quarter voxel vanishes, a thin wall is measured in quarter voxels) is refined by half again, up
    to MAX_REFINEMENT times the asked resolution within ``max_dofs`` (the best grid is kept). With
    ``max_dofs`` > 0, a model over that many degrees of freedom is coarsened (the eigen-solve
    grows faster than linearly with the DOFs; thick bodies keep their accuracy on coarse grids).
    """
    def attempt(level: int) -> tuple[VoxelGrid | None, float, int]:
        try:
            grid = voxelize(mesh, level)
        except ModalAnalysisError:
            return None, 0.0, 0
        share = float(grid.solid_fraction.sum()) * grid.pitch_m**3 / float(mesh.volume)
        return grid, share, 3 * len(hex_fem.element_nodes(grid.voxel_ijk)[0])

    grid, share, dofs = attempt(resolution)
    level, finest, best_error = resolution, MAX_REFINEMENT * resolution, abs(share - 1.0)
    while best_error > VOLUME_TOLERANCE and int(level * 1.5) <= finest:
        level = int(level * 1.5)
        finer, finer_share, finer_dofs = attempt(level)
        if finer is None or abs(finer_share - 1.0) >= best_error:
            continue  # quantised thin walls: a finer grid can measure worse; keep the best
        if grid is not None and 0 < max_dofs < finer_dofs:
            break
        grid, dofs, resolution, best_error = finer, finer_dofs, level, abs(finer_share - 1.0)
    while grid is not None and 0 < max_dofs < dofs and resolution > 2:
        resolution = max(2, min(resolution - 1, int(resolution * (max_dofs / dofs) ** (1 / 3))))
        grid, _, dofs = attempt(resolution)
    if grid is None:
        raise ModalAnalysisError(f"no solid voxel up to resolution {resolution}; the object is too thin")
    return grid
