"""Linear modal analysis of a solid object: voxel FEM, shift-invert eigen-solve, on-disk cache.

The object's watertight mesh is voxelised at metric scale (``resolution`` voxels along its
longest extent), stiffness and consistent mass are assembled from identical hexahedra
(:mod:`hex_fem`), and the lowest modes of K u = lambda M u come from ARPACK in shift-invert mode.
The six rigid-body modes are dropped, Rayleigh damping d = (alpha + beta lambda) / 2 is applied,
and modes outside the audible band are discarded. Mode shapes are mass-normalised
(u^T M u = 1, units 1/sqrt(kg)), so a unit impulse J along n at point p excites mode i with
displacement amplitude J (u_i(p) . n) / omega_i.

Each voxel's element matrices are scaled by its solid fraction (:mod:`voxel_grid`): mass by the
fraction (so the mass is exact), stiffness as in :func:`stiffness_scale`.
"""

from __future__ import annotations

import hashlib
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import trimesh
from threadpoolctl import threadpool_limits

from vamat_sensors.core import hex_fem
from vamat_sensors.core.scene_object import PhysicalMaterial
from vamat_sensors.core.voxel_grid import ModalAnalysisError, VoxelGrid, choose_grid

__all__ = ["CODE_VERSION", "ModalAnalysisError", "ModalCache", "ModalModel", "cache_key", "compute_modes",
           "default_cache_dir", "shift_invert_operator"]

LOG = logging.getLogger(__name__)

#: Bump when a change alters computed modes, so stale cache entries are not reused.
CODE_VERSION = "modal-6"
#: Eigenvalues below this (rad/s)^2 are rigid-body modes (1 Hz).
RIGID_LAMBDA = (2.0 * np.pi * 1.0) ** 2
#: Below this solid fraction a voxel's stiffness stops following the cube law (see stiffness_scale).
CUBE_LAW_FLOOR = 0.25




@dataclass(frozen=True)
class ModalModel:
    """The audible modes of one object (SI units), ready for strike synthesis."""

    grid: VoxelGrid
    node_ijk: np.ndarray  # (n_nodes, 3) int32 grid positions of the FEM nodes
    voxel_nodes: np.ndarray  # (n_voxels, 8) int32 node index of each voxel corner (hex_fem.CORNERS)
    eigenvalues: np.ndarray  # (k,) undamped omega^2, (rad/s)^2, ascending
    damping_1_s: np.ndarray  # (k,) modal decay rates d_i = (alpha + beta lambda_i) / 2, 1/s
    frequencies_hz: np.ndarray  # (k,) damped frequencies sqrt(lambda - d^2) / (2 pi), Hz
    mode_shapes: np.ndarray  # (n_nodes, 3, k) float32 mass-normalised displacements, 1/sqrt(kg)

    @property
    def n_modes(self) -> int:
        return int(self.eigenvalues.size)

    def displacement_at(self, point_m: np.ndarray) -> np.ndarray:
        """Interpolate the mode shapes trilinearly at a point; return (3, k).

        The point is taken in the solid voxel that contains it or, for surface points that the
        voxelisation put just outside, the nearest solid voxel (clamped to its faces).
        """
        local = (np.asarray(point_m, dtype=np.float64) - self.grid.origin_m) / self.grid.pitch_m
        voxel = self._nearest_voxel(local)
        frac = np.clip(local - self.grid.voxel_ijk[voxel], 0.0, 1.0)
        weights = np.prod(np.where(hex_fem.CORNERS == 1, frac, 1.0 - frac), axis=1)  # (8,)
        nodes = self.voxel_nodes[voxel]
        return np.einsum("n,nak->ak", weights, self.mode_shapes[nodes].astype(np.float64))

    def _nearest_voxel(self, local: np.ndarray) -> int:
        centres = self.grid.voxel_ijk + 0.5
        return int(np.argmin(np.abs(centres - local).max(axis=1)
                             + 1e-3 * np.linalg.norm(centres - local, axis=1)))


def compute_modes(mesh: trimesh.Trimesh, material: PhysicalMaterial, resolution: int, n_modes: int,
                  band_hz: tuple[float, float] = (20.0, 20000.0), max_dofs: int = 0) -> ModalModel:
    """Compute the lowest ``n_modes`` elastic modes of a solid and keep those in ``band_hz``.

    The grid may be finer or coarser than ``resolution`` asks: see :func:`choose_grid`.
    """
    started = time.perf_counter()
    grid = choose_grid(mesh, resolution, max_dofs)
    resolution = grid.resolution
    node_ijk, voxel_nodes = hex_fem.element_nodes(grid.voxel_ijk)
    n_dof = 3 * len(node_ijk)
    k_total = n_modes + 6
    if k_total >= n_dof - 1:
        raise ModalAnalysisError(f"{n_modes} modes asked of a model with only {n_dof} DOFs")
    stiffness = hex_fem.assemble(voxel_nodes, len(node_ijk), hex_fem.element_stiffness(
        grid.pitch_m, material.youngs_modulus_pa, material.poisson_ratio),
        stiffness_scale(grid.solid_fraction))
    mass = hex_fem.assemble(voxel_nodes, len(node_ijk),
                            hex_fem.element_mass(grid.pitch_m, material.density_kg_m3), grid.solid_fraction)
    assembled = time.perf_counter()
    # A small negative shift keeps K - sigma M positive definite (K alone is singular: rigid modes).
    sigma = -((2.0 * np.pi * band_hz[0]) ** 2)
    try:
        # ARPACK's many small dense operations slow down several-fold under multi-threaded BLAS
        # on a loaded machine; the sparse factorisation is single-threaded anyway.
        with threadpool_limits(limits=1, user_api="blas"):
            inverse = shift_invert_operator(stiffness, mass, sigma, node_ijk)
            # A seeded start vector: ARPACK's own is drawn from a generator whose state depends on
            # earlier calls, which turns the basis of equal-frequency modes run-dependent.
            start = np.random.default_rng(0).standard_normal(stiffness.shape[0])
            eigenvalues, vectors = spla.eigsh(stiffness, k=k_total, M=mass, sigma=sigma, which="LM",
                                              OPinv=inverse, v0=start)
    except (spla.ArpackNoConvergence, RuntimeError) as error:
        raise ModalAnalysisError(f"eigen-solve failed: {error}") from error
    order = np.argsort(eigenvalues)
    eigenvalues, vectors = eigenvalues[order], vectors[:, order]
    elastic = eigenvalues > RIGID_LAMBDA
    if int((~elastic).sum()) != 6:
        LOG.warning("found %d rigid-body modes instead of 6", int((~elastic).sum()))
    damping = 0.5 * (material.rayleigh_alpha + material.rayleigh_beta * eigenvalues)
    underdamped = eigenvalues > damping**2
    frequencies = np.sqrt(np.where(underdamped, eigenvalues - damping**2, 0.0)) / (2.0 * np.pi)
    keep = elastic & underdamped & (frequencies >= band_hz[0]) & (frequencies <= band_hz[1])
    # C order, as the cache loads them: the layout steers einsum's summation order in
    # displacement_at, so strided shapes would make a cold strike differ from a warm one by an ulp.
    shapes = np.ascontiguousarray(vectors[:, keep].reshape(len(node_ijk), 3, -1), dtype=np.float32)
    LOG.info("modal analysis at resolution %d: %d voxels, %d DOFs, %d audible modes up to %.0f Hz; "
             "voxels and assembly %.2f s, eigen-solve %.2f s", resolution, len(grid.voxel_ijk), n_dof,
             int(keep.sum()),
             frequencies[keep].max(initial=0.0), assembled - started, time.perf_counter() - assembled)
    return ModalModel(grid=grid, node_ijk=node_ijk, voxel_nodes=voxel_nodes, eigenvalues=eigenvalues[keep],
                      damping_1_s=damping[keep], frequencies_hz=frequencies[keep], mode_shapes=shapes)


def stiffness_scale(fraction: np.ndarray) -> np.ndarray:
    """Return the stiffness factor of voxels by solid fraction: phi^3, but phi CUBE_LAW_FLOOR^2 below it.

    A wall thinner than a voxel fills a fraction phi of it; bending stiffness goes as thickness
    cubed, so phi^3 makes it bend like the real wall (a 4 mm plate in 8 mm voxels: first mode
    within 6 %, against +115 % for phi). A sliver at the corner of a thick body would, under the
    same law, be a loose mass on a soft spring, ringing spuriously at phi times the element's
    frequency; the floor keeps such local modes above about a quarter of it, far above 20 kHz.
    """
    phi = np.asarray(fraction, dtype=np.float64)
    return phi * np.maximum(phi, CUBE_LAW_FLOOR) ** 2


def shift_invert_operator(stiffness: sp.csc_array, mass: sp.csc_array, sigma: float,
                          node_ijk: np.ndarray) -> spla.LinearOperator:
    """Return x -> (K - sigma M)^-1 x, factorised by SuperLU in nested-dissection order.

    K - sigma M is symmetric positive definite for sigma < 0, so diagonal pivots are stable and
    the fill-reducing order chosen here is kept (``DiagPivotThresh=0``).
    """
    nodes = hex_fem.nested_dissection(node_ijk)
    perm = (3 * nodes[:, None] + np.arange(3)).ravel()
    shifted = (stiffness - sigma * mass).tocsr()[perm][:, perm].tocsc()
    factor = spla.splu(shifted, permc_spec="NATURAL", options={"SymmetricMode": True,
                                                                 "DiagPivotThresh": 0.0})
    inverse_perm = np.empty_like(perm)
    inverse_perm[perm] = np.arange(len(perm))

    def solve(x: np.ndarray) -> np.ndarray:
        return factor.solve(np.asarray(x, dtype=np.float64).ravel()[perm])[inverse_perm]

    return spla.LinearOperator(shifted.shape, matvec=solve, dtype=np.float64)


def cache_key(mesh: trimesh.Trimesh, material: PhysicalMaterial, resolution: int, n_modes: int,
              band_hz: tuple[float, float] = (20.0, 20000.0), max_dofs: int = 0) -> str:
    """Hash everything the modes depend on: geometry, material, resolution, band and code version."""
    sha = hashlib.sha256(CODE_VERSION.encode())
    sha.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    sha.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    sha.update(repr((material.density_kg_m3, material.youngs_modulus_pa, material.poisson_ratio,
                     material.rayleigh_alpha, material.rayleigh_beta, int(resolution), int(n_modes),
                     tuple(float(f) for f in band_hz), int(max_dofs))).encode())
    return sha.hexdigest()[:32]


def default_cache_dir() -> Path:
    """Return ``$VAMAT_CACHE_DIR/modal`` or ``~/.cache/vamat/modal``."""
    base = os.environ.get("VAMAT_CACHE_DIR")
    return Path(base) / "modal" if base else Path.home() / ".cache" / "vamat" / "modal"


class ModalCache:
    """Modes on disk, one ``<key>.npz`` per object, material and resolution (no pickle)."""

    def __init__(self, directory: Path | None = None) -> None:
        self.directory = Path(directory) if directory else default_cache_dir()

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.npz"

    def load(self, key: str) -> ModalModel | None:
        """Return the cached model, or None when absent or unreadable."""
        path = self.path(key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                grid = VoxelGrid(origin_m=data["origin_m"], resolution=int(data["resolution"]),
                                 pitch_m=float(data["pitch_m"]),
                                 voxel_ijk=data["voxel_ijk"], solid_fraction=data["solid_fraction"])
                return ModalModel(grid=grid, node_ijk=data["node_ijk"], voxel_nodes=data["voxel_nodes"],
                                  eigenvalues=data["eigenvalues"],
                                  damping_1_s=data["damping_1_s"], frequencies_hz=data["frequencies_hz"],
                                  mode_shapes=data["mode_shapes"])
        except (OSError, KeyError, ValueError) as error:
            LOG.warning("ignoring unreadable modal cache entry %s: %s", path, error)
            return None

    def store(self, key: str, model: ModalModel) -> Path:
        """Write the model atomically (temporary file, then rename) and return its path."""
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.path(key)
        partial = path.with_name(f"{path.stem}.{os.getpid()}.partial.npz")
        np.savez(partial, origin_m=model.grid.origin_m, resolution=model.grid.resolution,
                 pitch_m=model.grid.pitch_m,
                 voxel_ijk=model.grid.voxel_ijk, solid_fraction=model.grid.solid_fraction,
                 node_ijk=model.node_ijk, voxel_nodes=model.voxel_nodes,
                 eigenvalues=model.eigenvalues,
                 damping_1_s=model.damping_1_s, frequencies_hz=model.frequencies_hz,
                 mode_shapes=model.mode_shapes)
        partial.replace(path)
        return path

    def modes(self, mesh: trimesh.Trimesh, material: PhysicalMaterial, resolution: int,
              n_modes: int, band_hz: tuple[float, float] = (20.0, 20000.0), max_dofs: int = 0) -> ModalModel:
        """Return the object's modes from the cache, computing and storing them when missing."""
        key = cache_key(mesh, material, resolution, n_modes, band_hz, max_dofs)
        model = self.load(key)
        if model is None:
            model = compute_modes(mesh, material, resolution, n_modes, band_hz, max_dofs)
            self.store(key, model)
        return model
