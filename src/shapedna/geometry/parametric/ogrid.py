"""Disks and spherical caps without a singular centre: the O-grid ("butterfly") parametrization.

The polar parametrization of a disk collapses an edge to the centre: the map
is singular there and the cells near the centre are needles (the number of
sectors is the same on every ring).  The O-grid covers the disk with five
smooth patches instead: an inner square ``[−a, a]²`` (identity map) and four
curved quadrilaterals between its sides and the circle,

    x(s, t) = (1 − t) S(s) + t C(s),     s, t ∈ [0, 1],

with ``S`` a side of the square and ``C`` the quarter of the circle it faces
(linear in the angle).  Neighbouring patches share their edges point for
point, so they are glued by position; the circle is exact; all cells are
near-equilateral on the surface.  A spherical cap is the same disk sent to
the sphere by the azimuthal equidistant map ``(X, Y) ↦ (sin(αr) X/r,
sin(αr) Y/r, cos(αr))``, ``r = |(X, Y)|`` — analytic, also at the pole.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ...errors import ShapeSpecError
from ..meshing.grids import grid_triangulation
from ..meshing.sizing import divisions
from .maps import ParametricPatch, SurfaceMap
from .shape import ParametricSurface

__all__ = ["INNER_HALF_SIDE", "ogrid_cap", "ogrid_disk"]

#: Half side of the inner square of the unit disk's O-grid (cells of about equal size inside and out).
INNER_HALF_SIDE = 0.45

PlanarMap = tuple[Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray], np.ndarray]]


def _rot(k: int) -> np.ndarray:
    c, s = round(math.cos(k * math.pi / 2)), round(math.sin(k * math.pi / 2))
    return np.array([[c, -s], [s, c]], dtype=np.float64)


def _planar_patches(n: int) -> list[tuple[np.ndarray, np.ndarray, PlanarMap]]:
    """The unit disk's five patches: parameter grid and planar map (point ``(q, 2)``, Jacobian ``(q, 2, 2)``)."""
    a = INNER_HALF_SIDE
    m = max(1, round(n * (1 - a) / (2 * a) * 1.15))  # radial divisions of the outer patches
    out = []
    uv, cells = grid_triangulation(np.linspace(-a, a, n + 1), np.linspace(-a, a, n + 1))

    def inner_point(q: np.ndarray) -> np.ndarray:
        return q.copy()

    def inner_jac(q: np.ndarray) -> np.ndarray:
        return np.broadcast_to(np.eye(2), (len(q), 2, 2)).copy()

    out.append((uv, cells, (inner_point, inner_jac)))
    uv, cells = grid_triangulation(np.linspace(0, 1, n + 1), np.linspace(0, 1, m + 1))
    for k in range(4):  # the side x = a (k = 0) and its rotations
        rot = _rot(k)

        def point(q: np.ndarray, rot=rot) -> np.ndarray:
            s, t = q[:, 0], q[:, 1]
            phi = (s - 0.5) * (math.pi / 2)
            side = np.column_stack([np.full(len(s), a), a * (2 * s - 1)])
            circle = np.column_stack([np.cos(phi), np.sin(phi)])
            return ((1 - t)[:, None] * side + t[:, None] * circle) @ rot.T

        def jac(q: np.ndarray, rot=rot) -> np.ndarray:
            s, t = q[:, 0], q[:, 1]
            phi = (s - 0.5) * (math.pi / 2)
            side = np.column_stack([np.full(len(s), a), a * (2 * s - 1)])
            circle = np.column_stack([np.cos(phi), np.sin(phi)])
            d_side = np.array([0.0, 2 * a])
            d_circle = (math.pi / 2) * np.column_stack([-np.sin(phi), np.cos(phi)])
            ds = (1 - t)[:, None] * d_side + t[:, None] * d_circle
            dt = circle - side
            return np.einsum("ij,qjk->qik", rot, np.stack([ds, dt], axis=2))

        out.append((uv, cells, (point, jac)))
    return out


def ogrid_disk(radius: float = 1.0, *, h: float | None = None, resolution: int | None = None) -> ParametricSurface:
    """The flat disk of ``radius`` on five smooth patches (inner square + four curved quads), exact circle.

    ``resolution`` is the number of divisions of the inner square's side
    (default 6); the circle gets ``4 · resolution`` segments.
    """
    if not radius > 0:
        raise ShapeSpecError(f"disk radius must be positive, got {radius}")
    n = divisions(2 * INNER_HALF_SIDE * radius, h, resolution, 6, "disk")
    name = f"disk:radius={radius}"
    patches = []
    for i, (uv, cells, (point, jac)) in enumerate(_planar_patches(n)):

        def p3(q: np.ndarray, point=point) -> np.ndarray:
            x = radius * point(q)
            return np.column_stack([x, np.zeros(len(q))])

        def j3(q: np.ndarray, jac=jac) -> np.ndarray:
            j = radius * jac(q)
            return np.concatenate([j, np.zeros((len(q), 1, 2))], axis=1)

        patches.append(ParametricPatch(uv, cells, SurfaceMap(p3, j3, name=f"{name}#{i}")))
    return ParametricSurface(tuple(patches), source=f"{name},resolution={n}", exact_area=math.pi * radius**2)


def _azimuthal(alpha: float, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Azimuthal equidistant map of the unit disk onto the cap of polar angle ``alpha``: points and 3×2 Jacobians.

    ``g(r) = sin(αr)/r`` and ``q(r) = g'(r)/r`` are even analytic functions;
    near ``r = 0`` their Taylor series are used.
    """
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    r = np.sqrt(r2)
    ar = alpha * r
    small = ar < 1e-3
    safe = np.where(small, 1.0, r)
    g = np.where(small, alpha * (1 - ar**2 / 6 + ar**4 / 120), np.sin(ar) / safe)
    q = np.where(
        small,
        alpha**3 * (-1 / 3 + ar**2 / 30 - ar**4 / 840),
        (ar * np.cos(ar) - np.sin(ar)) / safe**3,
    )
    pts = np.column_stack([g * x, g * y, np.cos(ar)])
    jac = np.empty((len(x), 3, 2))
    jac[:, 0, 0] = g + q * x * x
    jac[:, 0, 1] = q * x * y
    jac[:, 1, 0] = q * x * y
    jac[:, 1, 1] = g + q * y * y
    jac[:, 2, 0] = -alpha * g * x
    jac[:, 2, 1] = -alpha * g * y
    return pts, jac


def ogrid_cap(
    radius: float = 1.0, angle: float = math.pi / 2, *, h: float | None = None, resolution: int | None = None
) -> ParametricSurface:
    """Spherical cap of polar ``angle`` (π/2: hemisphere): the O-grid disk under the azimuthal equidistant map.

    ``resolution`` as for :func:`ogrid_disk` (default 6); the boundary circle is exact.
    """
    if not (radius > 0 and 0 < angle < math.pi):
        raise ShapeSpecError(f"a spherical cap needs radius > 0 and 0 < angle < π, got {radius}, {angle}")
    n = divisions(2 * INNER_HALF_SIDE * radius * angle, h, resolution, 6, "spherical cap")
    name = f"cap:radius={radius},angle={angle}"
    patches = []
    for i, (uv, cells, (point, jac)) in enumerate(_planar_patches(n)):

        def p3(q: np.ndarray, point=point) -> np.ndarray:
            return radius * _azimuthal(angle, point(q))[0]

        def j3(q: np.ndarray, point=point, jac=jac) -> np.ndarray:
            return radius * np.einsum("qij,qjk->qik", _azimuthal(angle, point(q))[1], jac(q))

        patches.append(ParametricPatch(uv, cells, SurfaceMap(p3, j3, name=f"{name}#{i}")))
    area = 2 * math.pi * radius**2 * (1 - math.cos(angle))
    return ParametricSurface(tuple(patches), source=f"{name},resolution={n}", exact_area=area)
