"""Curvature conspicuity: mesh saliency of Lee, Varshney and Jacobs (SIGGRAPH 2005).

On the mesh: mean curvature per vertex (cotangent Laplacian), Gaussian-weighted means over
scales sigma_i = i x eps (i = 2..6, eps = 0.3 % of the bounding-box diagonal),
S_i = |G(sigma_i) - G(2 sigma_i)|, each S_i normalised by (M - m)^2 and summed. The per-vertex
values are rendered into a view by casting the view's pixel rays against the mesh and
interpolating barycentrically. Without a mesh (a real
sensor), the same centre-surround runs on the mean curvature of the depth image.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np
import trimesh
from scipy import sparse
from scipy.spatial import cKDTree

from vamat_attention.core.pyramid import LOCAL_MAXIMA_THRESHOLD, normalise
from vamat_attention.core.view_geometry import cast_rays, pixel_rays

LOGGER = logging.getLogger(__name__)


@dataclass(frozen=True)
class MeshSaliencyConfig:
    """Lee et al.'s scales and the curvature estimate."""

    epsilon_fraction: float = 0.003  # eps as a fraction of the bounding-box diagonal
    scale_factors: tuple[int, ...] = (2, 3, 4, 5, 6)  # sigma_i = i x eps
    render_stride_px: int = 2  # cast one ray per stride x stride pixels, then upsample
    depth_scales_px: tuple[float, ...] = (2.0, 3.0, 4.0, 5.0, 6.0)  # sigma_i on depth images

    def __post_init__(self) -> None:
        if self.epsilon_fraction <= 0 or not self.scale_factors or min(self.scale_factors) <= 0:
            raise ValueError("epsilon_fraction and scale_factors must be positive")
        if self.render_stride_px < 1 or not self.depth_scales_px:
            raise ValueError("render_stride_px >= 1 and depth scales required")


def vertex_mean_curvature(mesh: trimesh.Trimesh) -> np.ndarray:
    """Return the signed mean curvature (1/m) per vertex, positive where the surface is convex.

    The cotangent Laplacian with mixed Voronoi vertex areas (Meyer et al. 2003):
    K_i = (1 / 2A_i) sum_j (cot a_ij + cot b_ij)(x_i - x_j) is the mean-curvature normal, H = |K| / 2,
    signed by the vertex normal. trimesh's ball-based ``discrete_mean_curvature_measure`` gives the
    same quantity but is some 50x slower on the study's meshes.
    """
    faces = np.asarray(mesh.faces)
    vertices = np.asarray(mesh.vertices)
    n = len(vertices)
    cotangents = 1.0 / np.tan(np.clip(np.asarray(mesh.face_angles), 1e-6, np.pi - 1e-6))
    rows = np.concatenate([faces[:, (k + 1) % 3] for k in range(3)])
    cols = np.concatenate([faces[:, (k + 2) % 3] for k in range(3)])
    weights = 0.5 * cotangents.T.ravel()  # the angle at corner k weighs the opposite edge
    w = sparse.csr_matrix((weights, (rows, cols)), shape=(n, n))
    w = w + w.T
    laplacian = np.asarray(w.sum(axis=1)).ravel()[:, None] * vertices - w @ vertices
    areas = np.bincount(faces.ravel(), weights=mixed_voronoi_areas(mesh, cotangents).ravel(), minlength=n)
    normal_vector = laplacian / np.maximum(areas, 1e-18)[:, None]  # = 2 H n
    sign = np.sign(np.einsum("ij,ij->i", normal_vector, np.asarray(mesh.vertex_normals)))
    return 0.5 * np.linalg.norm(normal_vector, axis=1) * sign


def mixed_voronoi_areas(mesh: trimesh.Trimesh, cotangents: np.ndarray) -> np.ndarray:
    """Return each face's area share of its three corners (F, 3): Voronoi, or 1/2 - 1/4 - 1/4 if obtuse."""
    triangles = np.asarray(mesh.triangles)
    # squared length of the edge opposite each corner
    opposite = np.stack([np.sum((triangles[:, (k + 2) % 3] - triangles[:, (k + 1) % 3]) ** 2, axis=1)
                         for k in range(3)], axis=1)
    weighted = opposite * cotangents
    voronoi = np.stack([(weighted[:, (k + 1) % 3] + weighted[:, (k + 2) % 3]) / 8.0 for k in range(3)],
                       axis=1)
    angles = np.asarray(mesh.face_angles)
    area = np.asarray(mesh.area_faces)[:, None]
    obtuse = angles > np.pi / 2
    fallback = np.where(obtuse, area / 2.0, area / 4.0)
    return np.where(obtuse.any(axis=1, keepdims=True), fallback, voronoi)


def _vertex_local_maxima_mean(values: np.ndarray, edges: np.ndarray) -> float:
    """Return the mean of the vertex local maxima (over the 1-ring) below the global maximum."""
    neighbour_max = np.full(len(values), -np.inf)
    np.maximum.at(neighbour_max, edges[:, 0], values[edges[:, 1]])
    np.maximum.at(neighbour_max, edges[:, 1], values[edges[:, 0]])
    high = float(values.max())
    peaks = values[(values >= neighbour_max) & (values > LOCAL_MAXIMA_THRESHOLD * high)]
    others = np.sort(peaks)[:-1]
    return float(others.mean()) if others.size else 0.0


def _normalise_on_mesh(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    low, high = float(values.min()), float(values.max())
    if high - low <= 1e-15:
        return np.zeros_like(values)
    scaled = (values - low) / (high - low)
    return scaled * (1.0 - _vertex_local_maxima_mean(scaled, edges)) ** 2


def mesh_saliency(mesh: trimesh.Trimesh, config: MeshSaliencyConfig = MeshSaliencyConfig()) -> np.ndarray:
    """Return Lee et al.'s saliency per vertex, scaled to [0, 1].

    All neighbourhoods come from one sparse distance matrix up to the widest cut-off (2 x 2 sigma_max),
    so each scale is a sparse matrix-vector product.
    """
    curvature = vertex_mean_curvature(mesh)
    vertices = np.asarray(mesh.vertices)
    epsilon = config.epsilon_fraction * float(np.linalg.norm(mesh.extents))
    sigmas = sorted({s * epsilon for f in config.scale_factors for s in (f, 2 * f)})
    tree = cKDTree(vertices)
    distances = tree.sparse_distance_matrix(tree, 2.0 * max(sigmas), output_type="coo_matrix")
    rows, cols, dist = distances.row, distances.col, distances.data
    n = len(vertices)
    smoothed: dict[float, np.ndarray] = {}
    for sigma in sigmas:
        inside = dist < 2.0 * sigma
        weights = np.exp(-dist[inside] ** 2 / (2.0 * sigma**2))
        matrix = sparse.csr_matrix((weights, (rows[inside], cols[inside])), shape=(n, n))
        matrix = matrix + sparse.identity(n, format="csr")  # the vertex itself (distance 0)
        total = np.asarray(matrix.sum(axis=1)).ravel()
        smoothed[sigma] = (matrix @ curvature) / total
    edges = np.asarray(mesh.edges_unique)
    saliency = np.zeros(n)
    for factor in config.scale_factors:
        sigma = factor * epsilon
        saliency += _normalise_on_mesh(np.abs(smoothed[sigma] - smoothed[2 * sigma]), edges)
    peak = float(saliency.max())
    LOGGER.debug("mesh saliency on %d vertices, %d neighbour pairs", n, len(dist))
    return saliency / peak if peak > 0 else saliency


def render_vertex_values(mesh: trimesh.Trimesh, values: np.ndarray, camera_matrix: np.ndarray,
                         pose: np.ndarray, shape: tuple[int, int], stride_px: int = 1) -> np.ndarray:
    """Render per-vertex values into a view (0 where no surface is seen), barycentric per pixel."""
    rows, cols = int(shape[0]), int(shape[1])
    grid_r, grid_c = np.mgrid[0:rows:stride_px, 0:cols:stride_px]
    pixels = np.stack([grid_r.ravel(), grid_c.ravel()], axis=1).astype(np.float64)
    origins, directions = pixel_rays(pixels + 0.5 * stride_px - 0.5, camera_matrix, pose)
    faces, locations = cast_rays(mesh, origins, directions)
    hit = faces >= 0
    image = np.zeros(len(pixels), dtype=np.float32)
    if hit.any():
        triangles = mesh.triangles[faces[hit]]
        barycentric = trimesh.triangles.points_to_barycentric(triangles, locations[hit])
        corner_values = np.asarray(values)[mesh.faces[faces[hit]]]
        image[hit] = np.clip((barycentric * corner_values).sum(axis=1), 0.0, None)
    small = image.reshape(grid_r.shape)
    if stride_px == 1:
        return small
    return cv2.resize(small, (cols, rows), interpolation=cv2.INTER_LINEAR)


def depth_mean_curvature(depth_m: np.ndarray, camera_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the mean curvature (1/m) of the depth surface and the mask where it is defined.

    The depth image is a graph z(x, y) over metric image-plane coordinates (pixel pitch z / f);
    H = ((1 + zx^2) zyy - 2 zx zy zxy + (1 + zy^2) zxx) / (2 (1 + zx^2 + zy^2)^1.5).
    Pixels within two pixels of a missing depth (silhouettes) are left out.
    """
    depth = np.asarray(depth_m, dtype=np.float32)
    valid = np.isfinite(depth) & (depth > 0)
    filled = np.where(valid, depth, float(np.median(depth[valid])) if valid.any() else 1.0).astype(np.float32)
    filled = cv2.GaussianBlur(filled, (0, 0), 1.0)
    pitch_x = filled / float(camera_matrix[0, 0])
    pitch_y = filled / float(camera_matrix[1, 1])
    zx = cv2.Sobel(filled, cv2.CV_32F, 1, 0, ksize=3) / 8.0 / pitch_x
    zy = cv2.Sobel(filled, cv2.CV_32F, 0, 1, ksize=3) / 8.0 / pitch_y
    zxx = cv2.Sobel(filled, cv2.CV_32F, 2, 0, ksize=3) / 4.0 / pitch_x**2
    zyy = cv2.Sobel(filled, cv2.CV_32F, 0, 2, ksize=3) / 4.0 / pitch_y**2
    zxy = cv2.Sobel(filled, cv2.CV_32F, 1, 1, ksize=3) / 4.0 / (pitch_x * pitch_y)
    numerator = (1 + zx**2) * zyy - 2 * zx * zy * zxy + (1 + zy**2) * zxx
    curvature = numerator / (2.0 * (1 + zx**2 + zy**2) ** 1.5)
    defined = cv2.erode(valid.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    return np.where(defined, curvature, 0.0).astype(np.float32), defined


def depth_saliency(depth_m: np.ndarray, camera_matrix: np.ndarray,
                   config: MeshSaliencyConfig = MeshSaliencyConfig()) -> np.ndarray:
    """Return Lee et al.'s centre-surround on the depth image's curvature, scaled to [0, 1]."""
    curvature, defined = depth_mean_curvature(depth_m, camera_matrix)
    saliency = np.zeros(curvature.shape, dtype=np.float32)
    weight = defined.astype(np.float32)
    for sigma in config.depth_scales_px:
        fine = _masked_blur(curvature, weight, sigma)
        coarse = _masked_blur(curvature, weight, 2.0 * sigma)
        saliency += normalise(np.abs(fine - coarse) * weight)
    peak = float(saliency.max())
    return saliency / peak if peak > 0 else saliency


def _masked_blur(values: np.ndarray, weight: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian-weighted mean over the defined pixels only (normalised convolution)."""
    numerator = cv2.GaussianBlur(values * weight, (0, 0), sigma)
    denominator = cv2.GaussianBlur(weight, (0, 0), sigma)
    return numerator / np.maximum(denominator, 1e-6)
