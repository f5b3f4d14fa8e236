"""Planar polygonal domains ("the user's own drum"), meshed with geometric grading toward singular corners.

The polygon's edges are cut to about the median edge length, it is triangulated
coarsely (ear clipping, then Lawson edge flips to the constrained Delaunay
triangulation) and every coarse triangle is subdivided uniformly.  At a corner
of interior angle ω the eigenfunctions (Dirichlet and Neumann) behave like
``r^α``, α = π/ω; unless α is an integer (90°, 60°, 45°, …) that caps the
convergence of every degree at ``h^(2α)`` (``h^(4/3)`` at 270°).  Around such
corners the two rows of the subdivision nearest to the corner are replaced by
layers that shrink geometrically (ratio σ, default 1/2) toward it, each cut into
segments of at most 45°: the eigenvalues then converge exponentially in the
number of layers (a factor ``σ^(-2α)`` per layer, measured on the L-shape), so a
high uniform degree reaches 1e-10 with no variable-degree elements (figures in
``benchmarks/corners.py``).  Points are merged by topology, not by position, so
a slit (two polygon vertices with equal coordinates, angle 2π at its tip) stays
open.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from ...errors import MeshError, MeshFormatError, ShapeSpecError
from ..mesh.triangle import TriangleMesh
from .grading import (
    CORNER_RATIO,
    CORNER_RING,
    SMALLEST_CELL,
    corner_exponents,
    graded_corners,
    layers_at_corners,
)

#: Most vertices a polygon may have: its coarse triangulation (ear clipping, Lawson flips) grows like n²–n³
#: in Python (300 vertices 1.1 s, 1000 12 s, 2000 52 s).
MOST_POLYGON_VERTICES = 1000
#: Most cells of a polygon's mesh before its corner layers (2e7: about 3 GB of P1 matrices).
MOST_POLYGON_CELLS = 20_000_000

__all__ = ["corner_exponents", "interior_angles", "layers_at_corners", "polygon_mesh", "read_polygon"]


def _signed_area(p: np.ndarray) -> float:
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def _orient(o: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Sign of the turn o → q → r (arrays of points, broadcast)."""
    return np.sign(
        (q[..., 0] - o[..., 0]) * (r[..., 1] - o[..., 1]) - (q[..., 1] - o[..., 1]) * (r[..., 0] - o[..., 0])
    )


def _segments_cross(a, b, c, d) -> bool:
    """Whether the segments ab and cd properly cross."""
    return bool(_orient(a, b, c) * _orient(a, b, d) < 0 and _orient(c, d, a) * _orient(c, d, b) < 0)


def _crossing_edges(p: np.ndarray) -> tuple[int, int] | None:
    """The first pair ``(i, j)`` of non-adjacent edges that properly cross, or None (all pairs at once)."""
    a, b = p, np.roll(p, -1, axis=0)
    n = len(p)
    ai, bi, aj, bj = a[:, None], b[:, None], a[None, :], b[None, :]
    cross = (_orient(ai, bi, aj) * _orient(ai, bi, bj) < 0) & (_orient(aj, bj, ai) * _orient(aj, bj, bi) < 0)
    i, j = np.nonzero(np.triu(cross, 2))
    keep = ~((i == 0) & (j == n - 1))  # the first and last edges are adjacent
    return (int(i[keep][0]), int(j[keep][0])) if keep.any() else None


def _check_polygon(p: np.ndarray) -> np.ndarray:
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise ShapeSpecError(f"a polygon needs at least 3 vertices (x, y), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ShapeSpecError("polygon vertices must be finite")
    if np.any(np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1) == 0):
        raise ShapeSpecError("polygon has repeated consecutive vertices")
    n = len(p)
    if n > MOST_POLYGON_VERTICES:
        raise ShapeSpecError(
            f"polygon has {n} vertices, more than {MOST_POLYGON_VERTICES}: its coarse triangulation would take "
            "too long; simplify the outline (the mesh is refined by h or resolution, not by more vertices)"
        )
    crossing = _crossing_edges(p)
    if crossing is not None:
        raise ShapeSpecError(f"polygon edges {crossing[0]} and {crossing[1]} cross; the polygon must be simple")
    if abs(_signed_area(p)) == 0:
        raise ShapeSpecError("polygon has zero area")
    p = p if _signed_area(p) > 0 else p[::-1].copy()
    # where the boundary turns back on itself the domain lies on both sides (a slit) or on neither (a needle)
    prev, nxt = np.roll(p, 1, axis=0) - p, np.roll(p, -1, axis=0) - p
    back = (prev[:, 0] * nxt[:, 1] - prev[:, 1] * nxt[:, 0] == 0) & (np.einsum("ij,ij->i", prev, nxt) > 0)
    for i in np.flatnonzero(back):
        d = nxt[i] / np.linalg.norm(nxt[i])
        eps = 1e-6 * min(np.linalg.norm(prev[i]), np.linalg.norm(nxt[i]))
        if not _inside(p, p[i] + eps * (d + np.array([-d[1], d[0]]))):
            raise ShapeSpecError(f"polygon vertex {i} is the tip of a needle of zero width outside the polygon")
    return p


def _inside(p: np.ndarray, q: np.ndarray) -> bool:
    """Whether the point ``q`` lies inside the polygon ``p`` (crossing number)."""
    a, b = p, np.roll(p, -1, axis=0)
    up = (a[:, 1] > q[1]) != (b[:, 1] > q[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        x = a[:, 0] + (q[1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return bool(np.count_nonzero(up & (x > q[0])) % 2)


def interior_angles(p: np.ndarray) -> np.ndarray:
    """Interior angle at each vertex of a counter-clockwise polygon, in (0, 2π].

    A vertex where the polygon turns back on itself is the tip of a slit (2π): its two
    edges lie on top of each other with the domain on both sides.
    """
    prev, nxt = np.roll(p, 1, axis=0) - p, np.roll(p, -1, axis=0) - p
    ang = np.mod(np.arctan2(prev[:, 1], prev[:, 0]) - np.arctan2(nxt[:, 1], nxt[:, 0]), 2 * np.pi)
    return np.where(ang == 0, 2 * np.pi, ang)


def ear_clip(p: np.ndarray) -> list[list[int]]:
    """Ear-clipping triangulation of the simple counter-clockwise polygon ``p`` ``(n, 2)``.

    Returns index triples in the polygon's own orientation.  Raises
    :class:`~shapedna.errors.MeshError` when no ear exists (a polygon that is
    not simple).
    """
    idx = list(range(len(p)))
    tris: list[list[int]] = []
    # vertices with equal coordinates (a slit's two sides) share a label: no ear is blocked by its own corner
    label = np.unique(p, axis=0, return_inverse=True)[1].ravel()

    def cross(o, a, b):
        return (a[..., 0] - o[0]) * (b[..., 1] - o[1]) - (a[..., 1] - o[1]) * (b[..., 0] - o[0])

    while len(idx) > 3:
        rest = np.array(idx)
        for j in range(len(idx)):
            i0, i1, i2 = idx[j - 1], idx[j], idx[(j + 1) % len(idx)]
            if cross(p[i0], p[i1], p[i2]) <= 0:
                continue
            q = p[rest[~np.isin(label[rest], label[[i0, i1, i2]])]]
            inside = (cross(p[i0], p[i1], q) >= 0) & (cross(p[i1], p[i2], q) >= 0) & (cross(p[i2], p[i0], q) >= 0)
            if inside.any():
                continue
            tris.append([i0, i1, i2])
            idx.pop(j)
            break
        else:
            raise MeshError("ear clipping found no ear: the polygon is not simple")
    tris.append(idx)
    return tris


def _delaunay_flips(p: np.ndarray, tris: list[list[int]]) -> list[list[int]]:
    """Lawson flips of interior edges until the triangulation is constrained-Delaunay.

    Where four points lie on a circle (a tie, common once long edges are cut) the diagonal
    through the point farthest from the polygon's centroid is taken: a choice that moves with
    the polygon under rotations and reflections, so that congruent polygons get congruent meshes.
    """
    cross = p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]
    centroid = ((p + np.roll(p, -1, axis=0)) * cross[:, None]).sum(axis=0) / (3 * cross.sum())
    far = np.linalg.norm(p - centroid, axis=1)
    for _ in range(10 * len(tris) ** 2 + 10):
        flipped = False
        edges: dict[tuple[int, int], list[int]] = {}
        for t, tri in enumerate(tris):
            for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
                edges.setdefault((min(a, b), max(a, b)), []).append(t)
        touched: set[int] = set()  # triangles flipped in this sweep: their edges' entries are stale
        for (a, b), ts in edges.items():
            if len(ts) != 2 or ts[0] in touched or ts[1] in touched:
                continue
            t1, t2 = ts
            c = next(v for v in tris[t1] if v not in (a, b))
            d = next(v for v in tris[t2] if v not in (a, b))

            def angle(at, u, w):
                x, y = p[u] - p[at], p[w] - p[at]
                return math.atan2(abs(x[0] * y[1] - x[1] * y[0]), float(x @ y))

            opposite = angle(c, a, b) + angle(d, a, b)
            tie = abs(opposite - math.pi) <= 1e-12 and max(far[c], far[d]) > max(far[a], far[b]) * (1 + 1e-12)
            if opposite > math.pi + 1e-12 or tie:
                # flip only if the quadrilateral is convex (c and d on opposite sides of ab, a and b of cd)
                if _segments_cross(p[a], p[b], p[c], p[d]):
                    new1, new2 = [c, d, a], [d, c, b]
                    for tri in (new1, new2):
                        if _signed_area(p[tri]) < 0:
                            tri.reverse()
                    tris[t1], tris[t2] = new1, new2
                    touched.update((t1, t2))
                    flipped = True
        if not flipped:
            return tris
    return tris


#: Long edges are cut (see :func:`_split_long_edges`) only up to this many polygon vertices.
MOST_VERTICES = 200


def _split_long_edges(p: np.ndarray, *, most: int = MOST_VERTICES) -> np.ndarray:
    """The polygon with every edge cut into ``round(length / median length)`` pieces (at most 8).

    Long edges next to short ones make the constrained Delaunay triangulation of the vertices
    alone produce slivers, which the uniform subdivision would copy into every cell.  The
    pieces are made longer where the polygon would exceed ``most`` vertices (ear clipping and
    the flips cost ``O(n³)``); a polygon with more vertices than that is left as it is.
    """
    length = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
    unit = float(np.median(length))
    pieces = np.clip(np.rint(length / unit), 1, 8).astype(np.intp)
    while pieces.sum() > max(most, len(p)):
        unit *= 1.25
        pieces = np.clip(np.rint(length / unit), 1, 8).astype(np.intp)
    start = np.repeat(np.arange(len(p)), pieces)
    t = (np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)) / np.repeat(pieces, pieces)
    return p[start] + t[:, None] * (np.roll(p, -1, axis=0)[start] - p[start])


def polygon_mesh(
    vertices: np.ndarray,
    *,
    h: float | None = None,
    resolution: int | None = None,
    corner_ratio: float = CORNER_RATIO,
    corner_layers: int | None = None,
    name: str = "polygon",
) -> TriangleMesh:
    """Mesh the simple polygon ``vertices`` ``(n, 2)`` (either orientation), graded toward singular corners.

    The polygon is triangulated coarsely (its edges cut to about the median edge length, ear
    clipping, then Lawson flips to the constrained Delaunay triangulation) and every coarse
    triangle is cut into ``m²``.  At every corner
    whose exponent α = π/ω is not an integer (re-entrant corners, slits, but also 135° or
    120°), the triangles touching it are replaced by geometric layers that shrink by
    ``corner_ratio`` toward it (see :func:`layers_at_corners`).  With degree-p elements the
    eigenvalues then converge exponentially in the number of layers instead of like ``h^(2α)``.
    A slit (a vertex of interior angle 2π, its two sides listed as separate vertices with
    equal coordinates) is kept open: points are merged by topology, not by position.

    Parameters
    ----------
    h : float, optional
        Target edge length (default: the longest coarse edge / 8).
    resolution : int, optional
        Subdivisions ``m`` of every coarse triangle edge (overrides ``h``).
    corner_ratio : float
        Ratio σ of successive layers, in (0, 1) (default 1/2; smaller needs fewer layers but
        loses more per layer at a given degree: 0.4 is as good at P8, 0.3 is not).
    corner_layers : int, optional
        Layers at every singular corner; default: from each corner's angle, so that the
        innermost cell leaves a relative eigenvalue error below 1e-10 (``0``: no grading),
        at most as many as keep the smallest cell above 1e-10 of the coordinates.

    Raises
    ------
    ShapeSpecError
        Fewer than 3 vertices, crossing edges, zero area, repeated consecutive vertices, a
        needle (an edge that turns back outside the polygon), or a grading parameter out of
        range (also ``corner_layers`` that would make cells below 1e-10 of the coordinates).
    """
    p = _check_polygon(np.asarray(vertices, dtype=np.float64))
    p = _split_long_edges(p)
    if not 0 < corner_ratio < 1:
        raise ShapeSpecError(f"corner_ratio must lie in (0, 1), got {corner_ratio}")
    if corner_layers is not None and (int(corner_layers) != corner_layers or corner_layers < 0):
        raise ShapeSpecError(f"corner_layers must be a non-negative integer, got {corner_layers}")
    tris = _delaunay_flips(p, ear_clip(p))
    coarse = np.array(tris, dtype=np.intp)
    edges = p[coarse] - p[np.roll(coarse, -1, axis=1)]
    longest = float(np.linalg.norm(edges, axis=2).max())
    if resolution is not None:
        m = int(resolution)
    elif h is not None:
        if not h > 0:
            raise ShapeSpecError(f"{name}: target edge length h must be positive, got {h}")
        m = max(1, math.ceil(longest / h))
    else:
        m = 8
    if m < 1:
        raise ShapeSpecError(f"resolution must be positive, got {m}")
    if len(coarse) * m * m > MOST_POLYGON_CELLS:  # before any array of that size is made
        raise ShapeSpecError(
            f"{name}: {len(coarse)} coarse triangles cut {m}×{m} make {len(coarse) * m * m:.2g} cells, more than "
            f"{MOST_POLYGON_CELLS:.0e}; give a larger h or a smaller resolution"
        )
    layers = layers_at_corners(interior_angles(p), ratio=corner_ratio)
    if corner_layers is not None:
        layers = np.where(layers > 0, int(corner_layers), 0)
    graded = np.flatnonzero(layers > 0)
    if len(graded):
        m = max(m, 2)
    ring = max(1, min(CORNER_RING, m // 2))  # the patches of two corners of one coarse triangle stay apart
    if len(graded):
        # cap the layers so that the smallest cell stays well above the coordinates' rounding
        length = np.linalg.norm(edges, axis=2)  # edge i of a coarse triangle joins corners i and i + 1
        shortest = np.full(len(p), np.inf)
        np.minimum.at(shortest, coarse.ravel(), length.ravel())
        np.minimum.at(shortest, np.roll(coarse, -1, axis=1).ravel(), length.ravel())
        size = SMALLEST_CELL * float(np.abs(p).max()) / (ring / m * shortest[graded])
        cap = np.floor(np.log(size) / math.log(corner_ratio)).astype(np.intp)
        if corner_layers is not None and np.any(layers[graded] > cap):
            raise ShapeSpecError(
                f"{name}: {corner_layers} corner layers of ratio {corner_ratio} make cells below "
                f"{SMALLEST_CELL:g} of the coordinates (at most {int(cap.min())} here)"
            )
        layers[graded] = np.minimum(layers[graded], np.maximum(cap, 1))
    points, cells = graded_corners(p, coarse, m, layers, corner_ratio, ring)
    per_corner = "/".join(str(x) for x in layers[graded])
    if len(graded) > 8:  # a digitized outline: every vertex is slightly singular, say it in short
        per_corner = f"{layers[graded].min()}-{layers[graded].max()} at {len(graded)} corners"
    grading = f",corner_ratio={corner_ratio:g},layers={per_corner}" if len(graded) else ""
    source = f"{name}:resolution={m}{grading}"
    mesh = TriangleMesh(points, cells, source=source, polyhedral=False, corner_term=True)  # the polygon itself
    if mesh.n_components != 1 or not mesh.is_manifold:
        raise MeshError(f"meshing {name} failed to produce a connected manifold mesh")
    return mesh


def read_polygon(path: str | Path) -> np.ndarray:
    """Vertices from a text file with one ``x y`` pair per line (``#`` comments allowed)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"polygon file not found: {path}")
    try:
        text = path.read_text(encoding="utf-8-sig")
        # no data at all: said here (loadtxt would warn; a warning filter is process-wide, files are read in threads)
        if not any(line.split("#", 1)[0].strip() for line in text.splitlines()):
            raise MeshFormatError(f"{path}: no vertices (the file is empty or holds only comments)")
        data = np.loadtxt(io.StringIO(text), comments="#", ndmin=2)
    except MeshFormatError:
        raise
    except ValueError as err:  # UnicodeDecodeError too: not a text file
        raise MeshFormatError(f"{path}: each line must hold two numbers 'x y' ({err})") from err
    if data.shape[1] != 2:
        raise MeshFormatError(f"{path}: each line must hold two numbers 'x y', found {data.shape[1]} columns")
    return data
