"""Mesh primitives: structured triangulations of grids and simplices, the icosahedron, Kuhn tetrahedra."""

from __future__ import annotations

import numpy as np

from ...errors import MeshError

__all__ = ["grid_triangulation", "icosahedron", "kuhn_grid", "triangle_subdivision"]


def grid_triangulation(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate the tensor grid ``u × v``; each rectangle is split along alternating diagonals.

    Returns ``uv`` ``(len(u)·len(v), 2)`` and ``cells`` ``(2(len(u)−1)(len(v)−1), 3)``.
    """
    nu, nv = len(u), len(v)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    uv = np.column_stack([uu.ravel(), vv.ravel()])
    i, j = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    v00 = i * nv + j
    v10, v01, v11 = v00 + nv, v00 + 1, v00 + nv + 1
    flip = (i + j) % 2 == 1
    t1 = np.where(flip[:, None], np.column_stack([v00, v10, v01]), np.column_stack([v00, v10, v11]))
    t2 = np.where(flip[:, None], np.column_stack([v10, v11, v01]), np.column_stack([v00, v11, v01]))
    return uv, np.vstack([t1, t2])


def triangle_subdivision(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Regular subdivision of the reference triangle into ``n²`` triangles.

    Returns barycentric-style parameters ``(u, v)`` with ``u, v ≥ 0, u + v ≤ 1``
    and the cells.
    """
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = (i + j) <= n
    i, j = i[keep], j[keep]
    index = np.full((n + 1, n + 1), -1, dtype=np.intp)
    index[i, j] = np.arange(len(i))
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    up = (a + b) <= n - 1
    a, b = a[up], b[up]
    cells = [np.column_stack([index[a, b], index[a + 1, b], index[a, b + 1]])]
    down = (a + b) <= n - 2
    a2, b2 = a[down], b[down]
    cells.append(np.column_stack([index[a2 + 1, b2], index[a2 + 1, b2 + 1], index[a2, b2 + 1]]))
    return np.column_stack([i, j]) / n, np.vstack(cells)


def icosahedron() -> tuple[np.ndarray, np.ndarray]:
    """The regular icosahedron inscribed in the unit sphere: 12 vertices and 20 triangles."""
    t = (1 + 5**0.5) / 2
    v = np.array(
        [
            [-1, t, 0],
            [1, t, 0],
            [-1, -t, 0],
            [1, -t, 0],
            [0, -1, t],
            [0, 1, t],
            [0, -1, -t],
            [0, 1, -t],
            [t, 0, -1],
            [t, 0, 1],
            [-t, 0, -1],
            [-t, 0, 1],
        ],
        dtype=float,
    )
    f = np.array(
        [
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ],
    )
    return v / np.linalg.norm(v, axis=1, keepdims=True), f


def kuhn_grid(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tetrahedra of the tensor grid ``x × y × z``: 6 per grid cell (Kuhn/Freudenthal).

    Every cell is split along its diagonal from the corner nearest the
    origin, coordinate by coordinate (so, in the positive octant, the main
    diagonal).  Neighbouring cells agree on their shared faces, also across
    the coordinate planes, and the tetrahedra respect the planes
    ``|x_i| = |x_j|`` wherever all axes share the same sorted coordinates
    (the structure the mapped ball and cylinder need).  Each axis must
    contain 0 or lie on one side of it, so that no cell straddles a
    coordinate plane.

    Returns
    -------
    points : ((len(x)·len(y)·len(z)), 3) array
    cells : (6 · cells, 4) int array
    """
    axes = [np.asarray(a, dtype=np.float64) for a in (x, y, z)]
    for a in axes:
        if np.any(a[:-1] < 0) and np.any(a[1:] > 0) and not np.any(a == 0):
            raise MeshError("each grid axis must contain 0 or lie on one side of it")
    n = [len(a) for a in axes]
    g = np.meshgrid(*axes, indexing="ij")
    pts = np.column_stack([c.ravel() for c in g])
    lo = np.meshgrid(*(np.arange(k - 1) for k in n), indexing="ij")
    lo = [c.ravel() for c in lo]
    # per axis: start at the lower grid line unless the cell lies on the negative side
    start = [np.where(axes[d][lo[d] + 1] <= 0, lo[d] + 1, lo[d]) for d in range(3)]
    step = [np.where(axes[d][lo[d] + 1] <= 0, -1, 1) for d in range(3)]

    def vid(idx):
        return (idx[0] * n[1] + idx[1]) * n[2] + idx[2]

    tets = []
    for perm in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        cur = [c.copy() for c in start]
        path = [vid(cur)]
        for d in perm:
            cur[d] = cur[d] + step[d]
            path.append(vid(cur))
        tets.append(np.column_stack(path))
    return pts, np.vstack(tets)
