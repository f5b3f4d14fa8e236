"""Make a triangle mesh of ``{F = 0}`` good: edge flips and tangential smoothing, vertices kept on the surface.

Marching tetrahedra leaves slivers wherever the surface passes close to a grid
point.  Rounds of (a) flipping every edge that is not locally Delaunay on the
surface (the two angles facing it sum to more than π), an independent set of
edges at a time, and (b) moving each vertex toward the area-weighted centroid
of its triangles within the tangent plane, then back onto the surface by
Newton steps, make the triangles well shaped (the default double torus:
smallest :func:`~shapedna.geometry.mesh.quality.triangle_shape_ratio` 0.34,
median 0.71 — equilateral is 0.87 — against 1e-3 and 0.42 from marching).
The topology — the vertices and the surface's genus — never changes; only
connectivity (flips) and positions do.
"""

from __future__ import annotations

import numpy as np

from ...errors import MeshError
from .functions import ImplicitFunction

__all__ = ["flip_edges", "relax_mesh", "snap_to_surface"]


def snap_to_surface(
    function: ImplicitFunction, points: np.ndarray, *, tol: float = 1e-13, steps: int = 50
) -> np.ndarray:
    """``points`` moved onto ``{F = 0}`` by Newton steps along the gradient (``x ← x − F ∇F/|∇F|²``).

    Raises
    ------
    MeshError
        The steps did not reach the surface (a point too far from it, or a critical point of ``F``).
    """
    x = np.array(points, dtype=np.float64)
    scale = float(np.ptp(x, axis=0).max()) or 1.0
    for _ in range(steps):
        f, g = function.derivatives(x)
        step = (f / np.einsum("ij,ij->i", g, g))[:, None] * g
        x -= step
        if np.abs(step).max() <= tol * scale:
            return x
    raise MeshError(f"points do not converge onto the surface {function.name} (largest step {np.abs(step).max():.1e})")


def _edges(triangles: np.ndarray) -> tuple[np.ndarray, ...]:
    """Each edge ``(a, b)`` of a closed manifold mesh, its two triangles and their vertices opposite it."""
    half = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    opposite = np.concatenate([triangles[:, 2], triangles[:, 0], triangles[:, 1]])
    face = np.tile(np.arange(len(triangles)), 3)
    key = np.sort(half, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    k = key[order]
    if len(k) % 2 or not np.array_equal(k[0::2], k[1::2]):
        raise MeshError("the mesh is not a closed manifold: some edge does not have exactly two triangles")
    first, second = order[0::2], order[1::2]
    return k[0::2], face[first], face[second], opposite[first], opposite[second]


def _angle(points: np.ndarray, at: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    a, b = points[u] - points[at], points[v] - points[at]
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))


def flip_edges(
    function: ImplicitFunction, points: np.ndarray, triangles: np.ndarray, *, rounds: int = 20
) -> np.ndarray:
    """Flip edges that are not locally Delaunay, an independent set per round, until none is left.

    An edge is flipped when its two facing angles sum to more than π, the new
    edge does not exist yet, and both new triangles face the same side of the
    surface.  In each round every triangle takes part in at most one flip (its
    worst edge), so the flips of one round never touch each other.
    """
    tri = np.array(triangles)
    n = len(points)
    for _ in range(rounds):
        edge, f1, f2, c, d = _edges(tri)
        a, b = edge[:, 0], edge[:, 1]
        excess = _angle(points, c, a, b) + _angle(points, d, a, b) - np.pi
        new_key = np.minimum(c, d).astype(np.int64) * n + np.maximum(c, d)
        normal = function.derivatives(0.5 * (points[a] + points[b]))[1]
        s1 = np.einsum("ij,ij->i", np.cross(points[c] - points[a], points[d] - points[a]), normal)
        s2 = np.einsum("ij,ij->i", np.cross(points[d] - points[b], points[c] - points[b]), normal)
        ok = (excess > 1e-9) & (s1 * s2 > 0) & ~np.isin(new_key, edge[:, 0].astype(np.int64) * n + edge[:, 1])
        cand = np.flatnonzero(ok)
        if not len(cand):
            break
        worst = np.full(len(tri), -np.inf)
        np.maximum.at(worst, f1[cand], excess[cand])
        np.maximum.at(worst, f2[cand], excess[cand])
        win = cand[(worst[f1[cand]] == excess[cand]) & (worst[f2[cand]] == excess[cand])]
        faces = np.concatenate([f1[win], f2[win]])
        _, first, counts = np.unique(faces, return_index=True, return_counts=True)
        clash = np.unique(faces[first[counts > 1]])  # equal excesses: keep such faces out of this round
        win = win[~(np.isin(f1[win], clash) | np.isin(f2[win], clash))]
        win = win[np.unique(new_key[win], return_index=True)[1]]  # two flips never make the same edge
        tri[f1[win]] = np.column_stack([a[win], c[win], d[win]])
        tri[f2[win]] = np.column_stack([b[win], d[win], c[win]])
    return tri


def _smooth(function: ImplicitFunction, points: np.ndarray, triangles: np.ndarray, steps: int) -> np.ndarray:
    """Tangential moves toward the area-weighted centroid of each vertex's triangles, back onto the surface."""
    p, n, flat = points, len(points), triangles.ravel()
    for _ in range(steps):
        v = p[triangles]
        area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
        moment = np.repeat(area[:, None] * v.mean(1), 3, axis=0)
        weight = np.bincount(flat, np.repeat(area, 3), n)
        centroid = np.column_stack([np.bincount(flat, moment[:, k], n) for k in range(3)]) / weight[:, None]
        g = function.derivatives(p)[1]
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        move = centroid - p
        move -= np.einsum("ij,ij->i", move, g)[:, None] * g
        p = snap_to_surface(function, p + 0.5 * move, tol=1e-10)
    return p


def relax_mesh(
    function: ImplicitFunction, points: np.ndarray, triangles: np.ndarray, *, rounds: int = 6, steps: int = 5
) -> tuple[np.ndarray, np.ndarray]:
    """Alternate :func:`flip_edges` and smoothing ``rounds`` times; every vertex ends on the surface to rounding."""
    p = snap_to_surface(function, points)
    tri = np.asarray(triangles)
    for _ in range(rounds):
        tri = flip_edges(function, p, tri)
        p = _smooth(function, p, tri, steps)
    return snap_to_surface(function, p), flip_edges(function, p, tri)
