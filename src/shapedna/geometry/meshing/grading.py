"""Geometric grading toward the singular corners of a polygon, and the uniform subdivision it replaces.

At a corner of interior angle ω the eigenfunctions behave like ``r^α``, α = π/ω;
unless α is an integer the corner caps the convergence of every degree.
:func:`layers_at_corners` decides how many layers each corner needs, and
:func:`graded_corners` replaces the two rows of the uniform subdivision
(:func:`subdivide`) nearest to each such corner by layers shrinking by σ toward
it.  Used by :func:`shapedna.geometry.meshing.polygon.polygon_mesh`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "CORNER_RATIO",
    "CORNER_RING",
    "CORNER_TOLERANCE",
    "SMALLEST_CELL",
    "corner_exponents",
    "graded_corners",
    "layers_at_corners",
    "subdivide",
]


#: Default ratio σ of successive layer sizes toward a singular corner (see :func:`polygon_mesh`).
CORNER_RATIO = 0.5
#: Rows of the uniform subdivision around a singular corner that the layers replace.
CORNER_RING = 2
#: The largest angle one cell of a layer spans at its corner (more segments where a coarse triangle is wider).
CORNER_SPAN = math.pi / 4
#: The smallest cell the layers make, relative to the largest coordinate (well above rounding).
SMALLEST_CELL = 1e-10
#: Default relative eigenvalue error the layers leave at the corners: ``s² σ^(2αL)`` below it.
CORNER_TOLERANCE = 1e-10


def corner_exponents(angles: np.ndarray) -> np.ndarray:
    """The leading exponent α = π/ω of the eigenfunctions at corners of interior angle ω.

    Dirichlet and Neumann eigenfunctions behave like ``r^α sin(αθ)`` (``cos``) there; the
    corner is singular (the eigenfunctions are not smooth) unless α is an integer.
    """
    return np.pi / np.asarray(angles, dtype=np.float64)


def layers_at_corners(
    angles: np.ndarray, *, ratio: float = CORNER_RATIO, tolerance: float = CORNER_TOLERANCE
) -> np.ndarray:
    """How many geometric layers each corner gets: 0 where α = π/ω is an integer (a smooth corner).

    The innermost cell of size ``h_min = σ^L h`` cannot resolve ``r^α``; it leaves a relative
    eigenvalue error of about ``s² (h_min/h)^(2α)``, ``s = |α − round(α)|`` the strength of the
    non-smooth part (it vanishes as α nears an integer).  ``L`` is the smallest number of layers
    that puts this below ``tolerance``: with σ = 1/2, 23 for 270° (α = 2/3), 32 for a slit
    (α = 1/2; :func:`polygon_mesh` caps the layers where the cells would come within 1e-10
    of the coordinates' rounding), 12 for 135° (α = 4/3).  The bound is conservative: on the
    L-shape the error of λ1 is ``6e-4 σ^(4L/3)`` (3e-13 at 23 layers), against ``s² = 0.11``.
    """
    alpha = corner_exponents(angles)
    strength = np.abs(alpha - np.round(alpha))
    layers = np.zeros(len(alpha), dtype=np.intp)
    singular = strength > 1e-9
    need = np.log(tolerance / strength[singular] ** 2) / (2 * alpha[singular] * math.log(ratio))
    layers[singular] = np.maximum(1, np.ceil(need)).astype(np.intp)
    return layers


def subdivide(p: np.ndarray, coarse: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cut every coarse triangle into ``m²``; points shared by coarse triangles are merged by topology.

    A point on a coarse edge is named by the edge's two polygon vertices and its position, not by its
    coordinates, so that the two sides of a slit (equal coordinates, different vertices) stay apart.
    Returns the points, the integer barycentric weights ``w`` ``(q, 3)`` of the reference
    subdivision (they sum to ``m``), its cells ``(s, 3)`` and each coarse triangle's point numbers
    ``(T, q)``.
    """
    from .grids import triangle_subdivision

    n = len(p)
    uv, sub_cells = triangle_subdivision(m)
    ij = np.rint(uv * m).astype(np.int64)
    w = np.column_stack([m - ij[:, 0] - ij[:, 1], ij[:, 0], ij[:, 1]])  # integer weights on tri[0..2]
    tri = coarse.astype(np.int64)
    nz = w > 0
    count = nz.sum(axis=1)
    code = np.empty((len(tri), len(w)), dtype=np.int64)
    vert = count == 1
    code[:, vert] = tri[:, np.argmax(w[vert], axis=1)]
    edge = np.flatnonzero(count == 2)
    if len(edge):
        c1 = np.argmax(nz[edge], axis=1)  # first nonzero corner
        c2 = 2 - np.argmax(nz[edge][:, ::-1], axis=1)  # last nonzero corner
        g1, g2 = tri[:, c1], tri[:, c2]
        lo, hi = np.minimum(g1, g2), np.maximum(g1, g2)
        s_hi = np.where(g2 > g1, w[edge, c2], w[edge, c1])
        code[:, edge] = n + (lo * n + hi) * m + s_hi
    inner = np.flatnonzero(count == 3)
    if len(inner):
        code[:, inner] = n + n * n * m + np.arange(len(tri))[:, None] * len(w) + inner
    pts = np.einsum("qk,tkd->tqd", w / m, p[coarse]).reshape(-1, 2)
    _, first, inverse = np.unique(code.ravel(), return_index=True, return_inverse=True)
    return pts[first], w, sub_cells, inverse.reshape(len(tri), len(w))


def _split_quads(q0: np.ndarray, q1: np.ndarray, q2: np.ndarray, q3: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Triangles of the quadrilaterals ``(q0, q1, q2, q3)`` (counter-clockwise), cut along the shorter diagonal."""
    d02 = np.linalg.norm(points[q0] - points[q2], axis=-1)
    d13 = np.linalg.norm(points[q1] - points[q3], axis=-1)
    s = d02 <= d13
    t1 = np.stack([q0, q1, np.where(s, q2, q3)], axis=-1)
    t2 = np.stack([np.where(s, q0, q1), q2, q3], axis=-1)
    return np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])


def _zipper(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """Triangles between two rows of points, equally spaced from the edge ``ca`` to the edge ``cb``.

    ``outer`` is the row farther from the corner ``c``; both run from ``ca`` to ``cb``.  The
    rows are merged by their relative positions (a zipper), counter-clockwise.
    """
    no, ni = len(outer) - 1, len(inner) - 1
    i = j = 0
    tris = []
    while i < no or j < ni:
        if j == ni or (i < no and (i + 1) / no <= (j + 1) / ni):
            tris.append([outer[i], outer[i + 1], inner[j]])
            i += 1
        else:
            tris.append([inner[j], outer[i], inner[j + 1]])
            j += 1
    return np.array(tris, dtype=np.intp)


def graded_corners(
    p: np.ndarray, coarse: np.ndarray, m: int, layers: np.ndarray, ratio: float, ring: int
) -> tuple[np.ndarray, np.ndarray]:
    """The uniform subdivision with the ``ring`` rows around every singular corner replaced by layers.

    In a coarse triangle ``(c, a, b)`` with a singular corner ``c``, the sub-triangle of the
    cells within ``ring`` rows of ``c`` (edges cut at ``f₀ = ring/m`` of ``ca`` and ``cb``) is
    re-meshed with rows at ``σ^l f₀``, ``l = 1..L``, each cut into ``n`` equal segments
    (``n = max(ring, ⌈angle at c / 45°⌉)``): a transition strip from the ``ring`` segments of the
    outer row to the first row (quadrilaterals if ``n = ring``, else a zipper), ``L − 1`` strips
    of ``n`` quadrilaterals (each cut along its shorter diagonal) and ``n`` triangles at ``c``
    of relative size ``σ^L f₀``.  Radially every cell there is at most ``(1 − σ)/σ`` times its
    distance from ``c``, angularly at most 45° wide; the rows outside are at most ``1/ring``
    times their distance.  The singular function ``r^α`` is smooth in the angle, so the rows
    need no more segments however small they get.  The cuts on an edge ``cv`` depend only on
    the edge, so the mesh is conforming; unused points are dropped.
    """
    points, w, sub_cells, index = subdivide(p, coarse, m)
    cell_index = index[:, sub_cells]  # (T, s, 3)
    keep = np.ones(cell_index.shape[:2], dtype=bool)
    extra_points = [points]
    n_points = len(points)
    on_edge: dict[tuple[int, int], np.ndarray] = {}
    new_cells = []

    def cuts(c: int, v: int) -> np.ndarray:
        nonlocal n_points
        if (c, v) not in on_edge:
            f = (ring / m) * ratio ** np.arange(1, layers[c] + 1)
            extra_points.append(p[c] + f[:, None] * (p[v] - p[c]))
            on_edge[c, v] = n_points + np.arange(len(f))
            n_points += len(f)
        return on_edge[c, v]

    wc = w[sub_cells]  # (s, 3, 3): the weights of each sub-cell's vertices
    for t, kc in zip(*np.nonzero(layers[coarse] > 0), strict=True):
        c, a, b = (int(coarse[t, (kc + i) % 3]) for i in range(3))
        kb = (kc + 2) % 3
        keep[t, (wc[:, :, kc] >= m - ring).all(axis=1)] = False
        row = np.flatnonzero(w[:, kc] == m - ring)
        outer = index[t, row[np.argsort(w[row, kb])]]  # the outer row, from edge ca to edge cb
        ca, cb = p[a] - p[c], p[b] - p[c]
        angle = math.atan2(abs(ca[0] * cb[1] - ca[1] * cb[0]), float(ca @ cb))
        n = max(ring, math.ceil(angle / CORNER_SPAN - 1e-9))  # segments of every layer
        grid = np.empty((layers[c], n + 1), dtype=np.intp)
        grid[:, 0], grid[:, -1] = cuts(c, a), cuts(c, b)
        if n > 1:
            f = (ring / m) * ratio ** np.arange(1, layers[c] + 1)
            u = np.arange(1, n)[:, None] / n
            inner = (1 - u) * ca + u * cb  # (n - 1, 2)
            extra_points.append((p[c] + f[:, None, None] * inner[None]).reshape(-1, 2))
            grid[:, 1:-1] = n_points + np.arange(layers[c] * (n - 1)).reshape(layers[c], n - 1)
            n_points += layers[c] * (n - 1)
        if n == ring:
            new_cells.append((outer[:-1], outer[1:], grid[0, 1:], grid[0, :-1]))
        else:
            new_cells.append(_zipper(outer, grid[0]))
        if layers[c] > 1:
            new_cells.append((grid[:-1, :-1], grid[:-1, 1:], grid[1:, 1:], grid[1:, :-1]))
        new_cells.append(np.column_stack([np.full(n, c), grid[-1, :-1], grid[-1, 1:]]))
    all_points = np.vstack(extra_points)
    parts = [cell_index[keep]]
    for cells in new_cells:
        parts.append(_split_quads(*cells, all_points) if isinstance(cells, tuple) else cells)
    cells = np.vstack(parts)
    used, cells = np.unique(cells, return_inverse=True)
    return all_points[used], cells.reshape(-1, 3)
