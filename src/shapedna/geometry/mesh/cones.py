"""Cone angles of a triangle mesh and the constant term of the heat trace they give (arrays in, numbers out)."""

from __future__ import annotations

import numpy as np

__all__ = ["cone_angle_sums", "cone_sum"]


def cone_angle_sums(points: np.ndarray, cells: np.ndarray, n_points: int) -> np.ndarray:
    """Total angle of the triangles at each vertex (2π at flat interior points, π at straight boundary points)."""
    p = np.asarray(points, dtype=np.float64)[cells]  # (m, 3, 3 or 2)
    angles = np.empty(cells.shape)
    for i in range(3):  # the three corners of every triangle at once
        u = p[:, (i + 1) % 3] - p[:, i]
        w = p[:, (i + 2) % 3] - p[:, i]
        cos = np.einsum("ij,ij->i", u, w) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        angles[:, i] = np.arccos(np.clip(cos, -1.0, 1.0))
    return np.bincount(cells.ravel(), weights=angles.ravel(), minlength=n_points)


def cone_sum(points: np.ndarray, cells: np.ndarray, boundary_edges: np.ndarray) -> float:
    """``Σ (φ² − α²)/(24πα)`` over the used vertices: φ = 2π inside, π on the boundary, α the cone angle.

    The constant term c₀ of the heat trace of the polyhedral surface itself (see
    :meth:`shapedna.geometry.TriangleMesh.discrete_constant_term`).
    """
    n = len(points)
    alpha = cone_angle_sums(points, cells, n)
    used = np.zeros(n, dtype=bool)
    used[cells.ravel()] = True
    on_boundary = np.zeros(n, dtype=bool)
    on_boundary[np.asarray(boundary_edges, dtype=np.int64).ravel()] = True
    full = np.where(on_boundary, np.pi, 2 * np.pi)[used]
    alpha = alpha[used]  # a vertex no cell uses (a welded-away copy) has no angle
    return float(((full**2 - alpha**2) / (24 * np.pi * alpha)).sum())
