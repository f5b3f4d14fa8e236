"""Surface-sensitive triangulation of a rectangular parameter domain, and mesh quality on the surface.

A uniform grid in the parameters is a poor mesh on the surface when the
parametrization is far from arc length (B-spline parameter lines that bunch
up, strong stretching).  Here the grid lines are placed at equal *surface*
arc length in each direction (the cumulative length along iso-lines, taken
at its maximum over the other direction so that no region is coarser than
``h``), and every grid cell is split along its shorter diagonal on the
surface.  This is the tensor-product form of the surface-sensitive meshing
the seed paper cites (Chen & Bishop 1997): triangles of roughly the target
surface size everywhere; it does not remove shear (a strongly skewed
parametrization still gives skewed triangles), which the reported quality
shows.
"""

from __future__ import annotations

import math

import numpy as np

from .parametric import ParametricSurface, SurfaceMap

__all__ = ["surface_grid", "surface_mesh_quality", "triangle_quality"]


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


def _place(t: np.ndarray, cum: np.ndarray, h: float) -> np.ndarray:
    """Parameter values splitting every line into pieces of surface length ≤ h (driven by the longest line)."""
    length = cum[-1].max()
    n = max(1, math.ceil(length / h))
    # the density of the combined length: use the pointwise maximum of the normalized speeds
    dens = np.max(np.diff(cum, axis=0) / np.maximum(cum[-1], 1e-300), axis=1)
    s = np.concatenate([[0.0], np.cumsum(dens)])
    s /= s[-1]
    return np.interp(np.linspace(0, 1, n + 1), s, t)


def surface_grid(
    smap: SurfaceMap,
    u_range: tuple[float, float],
    v_range: tuple[float, float],
    h: float,
    *,
    samples: int = 65,
    name: str = "",
) -> ParametricSurface:
    """Triangulate ``u_range × v_range`` so that triangles have surface edges of about ``h``.

    The result's ``notes`` carry its quality measured on the surface (see
    :func:`surface_mesh_quality`).
    """
    (u0, u1), (v0, v1) = u_range, v_range
    probe_u, probe_v = np.linspace(u0, u1, samples), np.linspace(v0, v1, samples)
    tu, cu = _arc_length_lines(smap, u0, u1, probe_v, 0, 4 * samples)
    tv, cv = _arc_length_lines(smap, v0, v1, probe_u, 1, 4 * samples)
    us, vs = _place(tu, cu, h), _place(tv, cv, h)
    nu, nv = len(us), len(vs)
    uu, vv = np.meshgrid(us, vs, indexing="ij")
    uv = np.column_stack([uu.ravel(), vv.ravel()])
    x, _ = smap.evaluate(uv)
    i, j = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
    v00 = (i * nv + j).ravel()
    v10, v01, v11 = v00 + nv, v00 + 1, v00 + nv + 1
    d1 = np.linalg.norm(x[v11] - x[v00], axis=1)
    d2 = np.linalg.norm(x[v10] - x[v01], axis=1)
    main = (d1 <= d2)[:, None]
    t1 = np.where(main, np.column_stack([v00, v10, v11]), np.column_stack([v00, v10, v01]))
    t2 = np.where(main, np.column_stack([v00, v11, v01]), np.column_stack([v10, v11, v01]))
    cells = np.vstack([t1, t2])
    surface = ParametricSurface.single(uv, cells, smap, source=name or f"{smap.name},h={h}")
    q = surface_mesh_quality(surface)
    note = (
        f"surface-sensitive grid {nu - 1}×{nv - 1}: min angle {q['min_angle_deg']:.1f}°, "
        f"min radius ratio {q['min_radius_ratio']:.3f}, edge lengths {q['min_edge']:.3g}–{q['max_edge']:.3g}"
    )
    return ParametricSurface(surface.patches, source=surface.source, notes=(note,))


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


def surface_mesh_quality(surface: ParametricSurface) -> dict[str, float]:
    """Quality of the triangles whose corners are the images of the parameter triangles.

    Returns the minimum and mean smallest angle, the minimum and mean radius
    ratio, and the range of edge lengths, all measured on the surface (chords).
    """
    angles, ratios, edges = [], [], []
    for patch, pts in zip(surface.patches, surface.vertex_points(), strict=True):
        tri = pts[patch.cells]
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
