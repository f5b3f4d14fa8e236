"""Surface-sensitive triangulation of a rectangular parameter domain, and mesh quality on the surface.

A uniform grid in the parameters is a poor mesh on the surface when the
parametrization is far from arc length (B-spline parameter lines that bunch
up, strong stretching).  :func:`surface_lattice` places rows of points at
equal *surface* spacing and spaces the points of every row by that row's own
surface arc length, shifted by half a step on alternate rows, so that the
triangles are nearly equilateral on the surface — the surface-sensitive
meshing the seed paper cites (Chen & Bishop 1997), for parameter rectangles.
It does not remove shear (a strongly skewed parametrization still gives
skewed triangles), which the reported quality shows.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .maps import SurfaceMap
from .shape import ParametricSurface

__all__ = ["surface_lattice", "surface_mesh_quality", "triangle_quality"]


def _arc_length_lines(smap: SurfaceMap, lo: float, hi: float, other: np.ndarray, axis: int, n: int) -> np.ndarray:
    """Cumulative surface length along ``axis`` on iso-lines at ``other``; max over the lines, normalized."""
    t = np.linspace(lo, hi, n)
    a, b = np.meshgrid(t, other, indexing="ij")
    uv = np.column_stack([a.ravel(), b.ravel()]) if axis == 0 else np.column_stack([b.ravel(), a.ravel()])
    _, jac = smap.evaluate(uv)
    speed = np.linalg.norm(jac[:, :, axis], axis=1).reshape(n, len(other))
    seg = 0.5 * (speed[1:] + speed[:-1]) * np.diff(t)[:, None]
    cum = np.vstack([np.zeros((1, len(other))), np.cumsum(seg, axis=0)])
    return t, cum  # (n,), (n, lines)


def _significant_breaks(breaks: np.ndarray, t: np.ndarray, cum: np.ndarray, h: float) -> np.ndarray:
    """The ends, and the interior breaks at least ``h/2`` of surface length from the last kept one and the end.

    ``t``, ``cum``: cumulative surface lengths along the lines of :func:`_arc_length_lines`.
    A break closer than that to its neighbour would cut a strip of sliver triangles; it is
    dropped, and the triangles there straddle its knot line.
    """
    pos = np.stack([np.interp(breaks, t, c) for c in cum.T], axis=1)  # (breaks, lines)
    keep = [0]
    for i in range(1, len(breaks) - 1):
        if np.max(pos[i] - pos[keep[-1]]) >= h / 2 and np.max(pos[-1] - pos[i]) >= h / 2:
            keep.append(i)
    keep.append(len(breaks) - 1)
    return breaks[keep]


def _place(t: np.ndarray, cum: np.ndarray, h: float, *, even: bool = False) -> np.ndarray:
    """Parameter values splitting every line into pieces of surface length ≤ h (driven by the longest line).

    ``even`` rounds the number of pieces up to an even number.
    """
    length = cum[-1].max()
    n = max(1, math.ceil(length / h))
    if even and n % 2:
        n += 1
    # the density of the combined length: use the pointwise maximum of the normalized speeds
    dens = np.max(np.diff(cum, axis=0) / np.maximum(cum[-1], 1e-300), axis=1)
    s = np.concatenate([[0.0], np.cumsum(dens)])
    s /= s[-1]
    return np.interp(np.linspace(0, 1, n + 1), s, t)


def triangle_quality(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest angle (degrees) and radius ratio ``2 r_in / r_circ`` (1 = equilateral) of triangles ``(m, 3, 3)``."""
    a = np.linalg.norm(p[:, 1] - p[:, 2], axis=1)
    b = np.linalg.norm(p[:, 2] - p[:, 0], axis=1)
    c = np.linalg.norm(p[:, 0] - p[:, 1], axis=1)
    s = 0.5 * (a + b + c)
    area = np.sqrt(np.maximum(s * (s - a) * (s - b) * (s - c), 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(area > 0, 8 * area**2 / (s * a * b * c), 0.0)  # 2r/R with r = A/s, R = abc/4A
        cos = np.clip(
            np.stack(
                [
                    (b * b + c * c - a * a) / (2 * b * c),
                    (a * a + c * c - b * b) / (2 * a * c),
                    (a * a + b * b - c * c) / (2 * a * b),
                ]
            ),
            -1,
            1,
        )
    return np.degrees(np.arccos(cos).min(axis=0)), ratio


def surface_mesh_quality(surface: ParametricSurface, *, skip_collapsed: bool = False) -> dict[str, float]:
    """Quality of the triangles whose corners are the images of the parameter triangles.

    Returns the minimum and mean smallest angle, the minimum and mean radius
    ratio, and the range of edge lengths, all measured on the surface (chords).
    ``skip_collapsed`` leaves out triangles with an edge collapsed to a point
    (at poles and centres; they are curved slivers by construction).
    """
    angles, ratios, edges = [], [], []
    for patch, pts in zip(surface.patches, surface.vertex_points(), strict=True):
        tri = pts[patch.cells]
        if skip_collapsed:
            e = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2)
            tri = tri[e.min(axis=1) > 1e-9 * max(e.max(), 1e-300)]
        ang, rr = triangle_quality(tri)
        angles.append(ang)
        ratios.append(rr)
        edges.append(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).ravel())
    ang, rr, ed = np.concatenate(angles), np.concatenate(ratios), np.concatenate(edges)
    return {
        "min_angle_deg": float(ang.min()),
        "mean_angle_deg": float(ang.mean()),
        "min_radius_ratio": float(rr.min()),
        "mean_radius_ratio": float(rr.mean()),
        "min_edge": float(ed.min()),
        "max_edge": float(ed.max()),
    }


def _zip_rows(a: np.ndarray, b: np.ndarray, ia: np.ndarray, ib: np.ndarray) -> np.ndarray:
    """Triangulate the strip between two rows of sorted parameter positions ``a`` and ``b``.

    Every edge of either row gets the vertex of the other row that lies over
    its midpoint (the merge of the two sequences of edge midpoints), which
    tiles the strip without overlaps.  ``ia``, ``ib`` are the vertex numbers.
    """
    ma, mb = 0.5 * (a[1:] + a[:-1]), 0.5 * (b[1:] + b[:-1])
    j = np.searchsorted(mb, ma, side="left")  # vertex of row b under A-edge i
    i = np.searchsorted(ma, mb, side="right")  # vertex of row a under B-edge j
    t1 = np.column_stack([ia[:-1], ia[1:], ib[j]])
    t2 = np.column_stack([ib[1:], ib[:-1], ia[i]])
    return np.vstack([t1, t2])


def surface_lattice(
    smap: SurfaceMap,
    u_range: tuple[float, float],
    v_range: tuple[float, float],
    h: float,
    *,
    u_breaks: np.ndarray | None = None,
    v_breaks: np.ndarray | None = None,
    samples: int = 65,
    name: str = "",
    exact_area: float | None = None,
) -> ParametricSurface:
    """Near-equilateral triangles of surface size ``h`` on the parameter rectangle.

    Rows are iso-lines ``v = const`` placed at surface spacing ``h·√3/2``; each
    row carries as many points as its own surface length needs (so a row
    that collapses to a point — a pole, the centre of a polar disk — has
    one interval, and the rings of a torus have more points outside than
    inside — but never fewer than a quarter of the longest row, so that a
    singular parametrization is still resolved), equally spaced in surface
    arc length and shifted by half a step on every other row; consecutive
    rows are zipped into triangles.  Seams and collapsed rows are glued later
    by position, like any parametrization.

    ``u_breaks`` / ``v_breaks`` are parameter values where the map is less
    smooth (the knots of a spline): every break is a row, and a point of
    every row, so that no triangle straddles a knot line and the integrals
    on each triangle are of a smooth function — except a break closer than
    ``h/2`` (surface length) to another or to the domain's edge, which would
    cut a strip of slivers (two nearly equal knots, a knot inserted next to
    another) and is not honoured.
    """
    ub, rows_v = _lattice_rows(smap, u_range, v_range, h, u_breaks, v_breaks, samples)
    uv, cells = _zip_lattice(_row_points(smap, ub, rows_v, h, samples), rows_v)
    surface = ParametricSurface.single(uv, cells, smap, source=name or f"{smap.name},h={h}", exact_area=exact_area)
    q = surface_mesh_quality(surface, skip_collapsed=True)
    note = (
        f"surface-sensitive lattice, {len(rows_v)} rows: min angle {q['min_angle_deg']:.1f}°, "
        f"mean radius ratio {q['mean_radius_ratio']:.3f}"
    )
    return ParametricSurface(surface.patches, source=surface.source, exact_area=exact_area, notes=(note,))


def _lattice_rows(
    smap: SurfaceMap,
    u_range: tuple[float, float],
    v_range: tuple[float, float],
    h: float,
    u_breaks: np.ndarray | None,
    v_breaks: np.ndarray | None,
    samples: int,
) -> tuple[np.ndarray, np.ndarray]:
    """The honoured u-breaks and the v-values of the rows (spaced ``h·√3/2`` on the surface)."""
    (u0, u1), (v0, v1) = u_range, v_range
    ub = np.unique(np.concatenate([[u0, u1], [] if u_breaks is None else np.asarray(u_breaks, float)]))
    vb = np.unique(np.concatenate([[v0, v1], [] if v_breaks is None else np.asarray(v_breaks, float)]))
    ub, vb = ub[(ub >= u0) & (ub <= u1)], vb[(vb >= v0) & (vb <= v1)]
    probe_u = np.linspace(u0, u1, samples)
    if len(ub) > 2:
        ub = _significant_breaks(ub, *_arc_length_lines(smap, u0, u1, np.linspace(v0, v1, samples), 0, 4 * samples), h)
    if len(vb) > 2:
        vb = _significant_breaks(vb, *_arc_length_lines(smap, v0, v1, probe_u, 1, 4 * samples), h)
    first = smap.evaluate(np.column_stack([probe_u, np.full(samples, v0)]))[0]
    last = smap.evaluate(np.column_stack([probe_u, np.full(samples, v1)]))[0]
    scale = float(np.ptp(first, axis=0).max()) or 1.0
    # periodic in v (rows v0 and v1 are the same curve): an even number of row intervals, so that the last row
    # has the offset of the first and the two coincide point by point
    periodic_v = len(vb) == 2 and bool(np.allclose(first, last, rtol=0, atol=1e-9 * scale))
    rows_v = [v0]
    for a, b in itertools.pairwise(vb):
        tv, cv = _arc_length_lines(smap, a, b, probe_u, 1, 2 * samples)
        rows_v.extend(_place(tv, cv, h * math.sqrt(3) / 2, even=periodic_v)[1:])
    rows_v = np.asarray(rows_v)
    return ub, rows_v


def _row_points(smap: SurfaceMap, ub: np.ndarray, rows_v: np.ndarray, h: float, samples: int) -> list[np.ndarray]:
    """The u-values of the points of every row, equally spaced in surface arc length, odd rows shifted."""
    spans = list(itertools.pairwise(ub))
    tt = [np.linspace(a, b, 2 * samples) for a, b in spans]
    # per row, per u-span: cumulative surface length, from one evaluation of the map at all sample points
    t_all = np.concatenate(tt)
    uu, vv = np.meshgrid(t_all, rows_v)
    _, jac = smap.evaluate(np.column_stack([uu.ravel(), vv.ravel()]))
    speeds = np.linalg.norm(jac[:, :, 0], axis=1).reshape(len(rows_v), len(spans), 2 * samples)
    seg = 0.5 * (speeds[:, :, 1:] + speeds[:, :, :-1]) * np.diff(np.stack(tt), axis=1)
    cum_all = np.concatenate([np.zeros((*seg.shape[:2], 1)), np.cumsum(seg, axis=2)], axis=2)
    cums = [list(row) for row in cum_all]
    counts = np.array([[math.ceil(c[-1] / h) for c in per] for per in cums])  # (rows, spans)
    floors = np.maximum(1, np.ceil(counts.max(axis=0) / 4)).astype(int)
    rows: list[np.ndarray | None] = []
    for r, per in enumerate(cums):
        if sum(c[-1] for c in per) <= 1e-9 * h:  # a collapsed row: positions of its neighbour, below
            rows.append(None)
            continue
        pieces = []
        for k, (cum, t) in enumerate(zip(per, tt, strict=True)):
            n = max(int(floors[k]), int(counts[r, k]))
            s = np.concatenate([[0.0], (np.arange(n) + 0.5) / n, [1.0]]) if r % 2 else np.arange(n + 1) / n
            u = np.interp(s * cum[-1], cum, t) if cum[-1] > 0 else t[0] + (t[-1] - t[0]) * s
            pieces.append(u if k == 0 else u[1:])
        rows.append(np.concatenate(pieces))
    for r in range(len(rows)):
        if rows[r] is None:
            near = [q for q in (r + 1, r - 1) if 0 <= q < len(rows) and rows[q] is not None]
            if not near:
                raise ValueError(f"surface map {smap.name} collapses every row of its parameter domain")
            rows[r] = rows[near[0]]
    return rows


def _zip_lattice(rows: list[np.ndarray], rows_v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parameter points of all rows and the triangles between consecutive rows."""
    uv_all, cells, offset, prev = [], [], 0, None
    for u, v in zip(rows, rows_v, strict=True):
        ids = offset + np.arange(len(u))
        uv_all.append(np.column_stack([u, np.full_like(u, v)]))
        if prev is not None:
            cells.append(_zip_rows(prev[0], u, prev[1], ids))
        prev = (u, ids)
        offset += len(u)
    uv = np.vstack(uv_all)
    return uv, np.vstack(cells)
