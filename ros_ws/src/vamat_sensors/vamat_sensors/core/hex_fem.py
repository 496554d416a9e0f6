"""Linear-elastic finite elements on a voxel grid: 8-node trilinear hexahedra, assembled sparse.

Every element of a voxel grid is the same cube, so the element stiffness (2x2x2 Gauss points,
isotropic C(E, nu)) and the consistent mass are computed once per pitch and material and
scattered into scipy.sparse matrices with numpy index arrays. Degrees of freedom are ordered
``3 * node + axis`` (x, y, z); units are SI (m, Pa, kg/m^3), so K is in N/m and M in kg.
"""

from __future__ import annotations

import itertools

import numpy as np
import scipy.sparse as sp

#: The eight corners of a unit cube as (i, j, k) offsets; corner n = i + 2 j + 4 k.
CORNERS: np.ndarray = np.array([(i, j, k) for k, j, i in itertools.product((0, 1), repeat=3)],
                               dtype=np.int64)

_GAUSS = 1.0 / np.sqrt(3.0)


def elasticity_matrix(youngs_modulus_pa: float, poisson_ratio: float) -> np.ndarray:
    """Return the 6x6 isotropic constitutive matrix C (Voigt order xx, yy, zz, yz, xz, xy), Pa."""
    if not -1.0 < poisson_ratio < 0.5:
        raise ValueError(f"Poisson ratio {poisson_ratio} outside (-1, 0.5)")
    e, nu = youngs_modulus_pa, poisson_ratio
    lam = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = e / (2.0 * (1.0 + nu))
    c = np.zeros((6, 6))
    c[:3, :3] = lam
    c[np.arange(3), np.arange(3)] += 2.0 * mu
    c[np.arange(3, 6), np.arange(3, 6)] = mu
    return c


def element_stiffness(pitch_m: float, youngs_modulus_pa: float, poisson_ratio: float) -> np.ndarray:
    """Return the 24x24 stiffness of a cube of side ``pitch_m`` by 2x2x2 Gauss quadrature, N/m."""
    c = elasticity_matrix(youngs_modulus_pa, poisson_ratio)
    signs = 2.0 * CORNERS - 1.0  # corner positions in natural coordinates, -1 or +1
    half = pitch_m / 2.0  # dx / dxi
    ke = np.zeros((24, 24))
    for gauss in itertools.product((-_GAUSS, _GAUSS), repeat=3):
        xi = np.asarray(gauss)
        # dN_n/dxi_a = s_na / 8 * prod_{b != a} (1 + s_nb xi_b)
        factors = 1.0 + signs * xi
        grad = np.empty((8, 3))
        for axis in range(3):
            others = [b for b in range(3) if b != axis]
            grad[:, axis] = signs[:, axis] / 8.0 * factors[:, others[0]] * factors[:, others[1]]
        grad /= half
        b = np.zeros((6, 24))
        for n in range(8):
            gx, gy, gz = grad[n]
            cols = slice(3 * n, 3 * n + 3)
            b[:, cols] = [[gx, 0, 0], [0, gy, 0], [0, 0, gz], [0, gz, gy], [gz, 0, gx], [gy, gx, 0]]
        ke += b.T @ c @ b * half**3
    return ke


def element_mass(pitch_m: float, density_kg_m3: float) -> np.ndarray:
    """Return the 24x24 consistent mass of a cube: rho h^3 / 216 times 8, 4, 2, 1 by corner distance."""
    distance = np.abs(CORNERS[:, None, :] - CORNERS[None, :, :]).sum(axis=2)
    scalar = density_kg_m3 * pitch_m**3 / 216.0 * 2.0 ** (3 - distance)
    return np.kron(scalar, np.eye(3))


def element_nodes(voxel_ijk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Number the corner nodes of the voxels.

    Returns ``(node_ijk, voxel_nodes)``: the (n_nodes, 3) integer grid positions of the nodes
    (in lexicographic order) and the (n_voxels, 8) node index of each voxel corner.
    """
    corners = voxel_ijk[:, None, :].astype(np.int64) + CORNERS[None, :, :]
    node_ijk, inverse = np.unique(corners.reshape(-1, 3), axis=0, return_inverse=True)
    return node_ijk.astype(np.int32), inverse.reshape(-1, 8).astype(np.int32)


def assemble(voxel_nodes: np.ndarray, n_nodes: int, element_matrix: np.ndarray,
             scale: np.ndarray | None = None) -> sp.csc_array:
    """Scatter the 24x24 element matrix, times each voxel's ``scale``, into the global CSC matrix."""
    dofs = (3 * voxel_nodes[:, :, None].astype(np.int64) + np.arange(3)).reshape(-1, 24)
    rows = np.broadcast_to(dofs[:, :, None], (len(dofs), 24, 24)).ravel()
    cols = np.broadcast_to(dofs[:, None, :], (len(dofs), 24, 24)).ravel()
    factors = np.ones(len(dofs)) if scale is None else np.asarray(scale, dtype=np.float64)
    data = (factors[:, None, None] * element_matrix[None, :, :]).ravel()
    size = 3 * n_nodes
    return sp.coo_array((data, (rows, cols)), shape=(size, size)).tocsc()


def nested_dissection(node_ijk: np.ndarray, leaf_size: int = 64) -> np.ndarray:
    """Order grid nodes by geometric nested dissection; return the node permutation.

    A plane of nodes splits the grid's longest axis; hexahedra only couple nodes at most one
    step apart, so the two sides are independent and the plane (the separator) goes last.
    Recursing gives the fill-reducing order METIS would find on a voxel grid: SuperLU's
    COLAMD/MMD orderings fill two to three times more on solid 3D grids.
    """
    ijk = np.asarray(node_ijk, dtype=np.int64)

    def order(indices: np.ndarray) -> list[np.ndarray]:
        if len(indices) <= leaf_size:
            return [indices]
        coords = ijk[indices]
        low, high = coords.min(axis=0), coords.max(axis=0)
        axis = int(np.argmax(high - low))
        if high[axis] - low[axis] < 2:
            return [indices]
        plane = int(np.clip(np.median(coords[:, axis]), low[axis] + 1, high[axis] - 1))
        column = coords[:, axis]
        return [*order(indices[column < plane]), *order(indices[column > plane]),
                indices[column == plane]]

    return np.concatenate(order(np.arange(len(ijk))))
