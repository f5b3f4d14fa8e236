"""Straight-sided meshes of the built-in shapes: flat rectangles, polygonal disks, icospheres, tori, boxes.

The flat ones (``square``, ``rectangle``, ``box``) are exact; the spectra of the
polyhedral ones (``icosphere``, ``torus-mesh``, ``polygon-disk``) converge to those
of the smooth shapes only as the mesh is refined, with an O(h²) geometric error
whatever the element degree.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import ShapeSpecError
from ..mesh.tet import TetMesh
from ..mesh.topology import unique_edges
from ..mesh.triangle import TriangleMesh
from .grids import grid_triangulation, icosahedron, kuhn_grid
from .sizing import divisions

__all__ = [
    "box_mesh",
    "box_tet_mesh",
    "cube_mesh",
    "disk_mesh",
    "icosphere",
    "rectangle_mesh",
    "square_mesh",
    "torus_mesh",
]


def rectangle_mesh(
    a: float = 1.0, b: float = 1.0, *, h: float | None = None, resolution: int | None = None
) -> TriangleMesh:
    """Structured triangulation of ``[0, a] × [0, b]`` (z = 0), diagonals alternating cell by cell.

    ``resolution`` is the number of divisions of the shorter side; otherwise
    ``h`` is the target edge length (default: 16 divisions of the shorter side).
    """
    if not (a > 0 and b > 0):
        raise ShapeSpecError(f"rectangle sides must be positive, got a={a}, b={b}")
    short = min(a, b)
    n_short = divisions(short, h, resolution, 16)
    hh = short / n_short
    nx, ny = max(1, round(a / hh)), max(1, round(b / hh))
    uv, tris = grid_triangulation(np.linspace(0, a, nx + 1), np.linspace(0, b, ny + 1))
    return TriangleMesh(uv, tris, source=f"rectangle:a={a},b={b},resolution={n_short}", polyhedral=False)


def square_mesh(a: float = 1.0, *, h: float | None = None, resolution: int | None = None) -> TriangleMesh:
    """Structured triangulation of the square ``[0, a]²``."""
    mesh = rectangle_mesh(a, a, h=h, resolution=resolution)
    n = divisions(a, h, resolution, 16)
    return TriangleMesh(mesh.points, mesh.cells, source=f"square:a={a},resolution={n}", polyhedral=False)


def disk_mesh(radius: float = 1.0, *, h: float | None = None, resolution: int | None = None) -> TriangleMesh:
    """Polygonal disk: concentric rings of ``6 i`` points, Delaunay-triangulated.

    ``resolution`` is the number of rings (default 12).  The boundary is the
    inscribed regular polygon with ``6 · rings`` sides.
    """
    from scipy.spatial import Delaunay

    if not radius > 0:
        raise ShapeSpecError(f"disk radius must be positive, got {radius}")
    n = divisions(radius, h, resolution, 12)
    pts = [np.zeros((1, 2))]
    for i in range(1, n + 1):
        t = 2 * np.pi * (np.arange(6 * i) + 0.5 * (i % 2)) / (6 * i)
        pts.append(radius * i / n * np.column_stack([np.cos(t), np.sin(t)]))
    p2 = np.vstack(pts)
    tri = Delaunay(p2).simplices
    return TriangleMesh(p2, tri, source=f"polygon-disk:radius={radius},resolution={n}")


_ICO_CACHE: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def icosphere(radius: float = 1.0, *, h: float | None = None, resolution: int | None = None) -> TriangleMesh:
    """Subdivided icosahedron with vertices on the sphere of ``radius``.

    ``resolution`` is the number of midpoint subdivisions (default 4: 2,562
    vertices); ``10 · 4^s + 2`` vertices in general.  With ``h`` the level is
    the smallest whose mean edge is at most ``h``.
    """
    if not radius > 0:
        raise ShapeSpecError(f"sphere radius must be positive, got {radius}")
    if resolution is not None:
        level = int(resolution)
        if not 0 <= level <= 10:
            raise ShapeSpecError(f"icosphere subdivision level must be in 0..10, got {resolution}")
    elif h is not None:
        if not h > 0:
            raise ShapeSpecError(f"target edge length h must be positive, got {h}")
        # icosahedron edge on the unit sphere ≈ 1.05; each level halves it
        level = max(0, math.ceil(math.log2(1.05 * radius / h)))
        level = min(level, 10)
    else:
        level = 4
    if level not in _ICO_CACHE:
        v, f = icosahedron()
        for _ in range(level):
            edges, tri_edges = unique_edges(f)
            mid = v[edges].mean(axis=1)
            mid /= np.linalg.norm(mid, axis=1, keepdims=True)
            e = tri_edges + len(v)  # local edges (0,1), (0,2), (1,2)
            a, b, c = f[:, 0], f[:, 1], f[:, 2]
            ab, ac, bc = e[:, 0], e[:, 1], e[:, 2]
            f = np.vstack([np.column_stack(t) for t in ((a, ab, ac), (b, bc, ab), (c, ac, bc), (ab, bc, ac))])
            v = np.vstack([v, mid])
        _ICO_CACHE[level] = (v, f)
    v, f = _ICO_CACHE[level]
    return TriangleMesh(radius * v, f, source=f"icosphere:radius={radius},resolution={level}")


def torus_mesh(
    R: float = 2.0, r: float = 1.0, *, h: float | None = None, resolution: int | None = None
) -> TriangleMesh:
    """Torus of revolution (tube radius ``r`` around a circle of radius ``R``).

    ``resolution`` is the number of divisions around the tube (default 16);
    the long direction gets proportionally more.
    """
    if not (R > r > 0):
        raise ShapeSpecError(f"a torus needs R > r > 0, got R={R}, r={r}")
    nv = max(3, divisions(2 * np.pi * r, h, resolution, 16))
    nu = max(3, round(nv * (R + r) / r)) if h is None else max(3, math.ceil(2 * np.pi * (R + r) / h))
    u, v = np.meshgrid(2 * np.pi * np.arange(nu) / nu, 2 * np.pi * np.arange(nv) / nv, indexing="ij")
    pts = np.column_stack(
        [((R + r * np.cos(v)) * np.cos(u)).ravel(), ((R + r * np.cos(v)) * np.sin(u)).ravel(), (r * np.sin(v)).ravel()]
    )
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    v00 = (i * nv + j).ravel()
    v10 = (((i + 1) % nu) * nv + j).ravel()
    v01 = (i * nv + (j + 1) % nv).ravel()
    v11 = (((i + 1) % nu) * nv + (j + 1) % nv).ravel()
    tris = np.vstack([np.column_stack([v00, v10, v11]), np.column_stack([v00, v11, v01])])
    return TriangleMesh(pts, tris, source=f"torus-mesh:R={R},r={r},resolution={nv}")


def box_mesh(a: float = 1.0, b: float = 1.0, c: float = 1.0, *, h: float | None = None, resolution: int | None = None):
    """Structured tetrahedral box; ``resolution`` divisions of the shortest side (default 6)."""
    if not (a > 0 and b > 0 and c > 0):
        raise ShapeSpecError(f"box sides must be positive, got {a}, {b}, {c}")
    n = divisions(min(a, b, c), h, resolution, 6, "box")
    return box_tet_mesh(a, b, c, n=n, source=f"box:a={a},b={b},c={c},resolution={n}")


def cube_mesh(a: float = 1.0, *, h: float | None = None, resolution: int | None = None):
    """Structured tetrahedral cube."""
    return box_mesh(a, a, a, h=h, resolution=resolution)


def box_tet_mesh(a: float = 1.0, b: float = 1.0, c: float = 1.0, *, n: int = 4, source: str = "") -> TetMesh:
    """Structured mesh of ``[0,a]×[0,b]×[0,c]``: ``n`` divisions along the shortest side, 6 tets per cell.

    Every cell is split along its main diagonal (Kuhn/Freudenthal), which
    matches across neighbouring cells, so the mesh is conforming.
    """
    short = min(a, b, c)
    nx, ny, nz = (max(1, round(n * s / short)) for s in (a, b, c))
    pts, tets = kuhn_grid(np.linspace(0, a, nx + 1), np.linspace(0, b, ny + 1), np.linspace(0, c, nz + 1))
    return TetMesh(pts, tets, source=source or f"box:a={a},b={b},c={c},resolution={n}", polyhedral=False)
