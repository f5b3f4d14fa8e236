"""Built-in surfaces with exact geometry (parametrized, no geometric discretization error).

Each builder returns a :class:`~shapedna.geometry.parametric.ParametricSurface`
whose parameter triangulation is glued where the map identifies points: the
torus is periodic in both directions, the cylinder in one, the polar disk
has its centre collapsed to one point, and the sphere is a cube-sphere of
twenty radially projected icosahedron faces glued along their edges.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import ShapeSpecError
from ..meshing.grids import grid_triangulation, icosahedron, triangle_subdivision
from ..meshing.sizing import divisions
from .maps import ParametricPatch, SurfaceMap
from .shape import ParametricSurface

__all__ = [
    "annulus_surface",
    "cylinder_surface",
    "disk_surface",
    "ellipsoid_surface",
    "hemisphere_surface",
    "sphere_surface",
    "spherical_cap_surface",
    "torus_surface",
]


def _projected_face_map(corners: np.ndarray, axes: np.ndarray, name: str) -> SurfaceMap:
    """``(u, v) ↦ A · x/|x|`` with ``x = c₀ + u (c₁ − c₀) + v (c₂ − c₀)`` on a flat icosahedron face."""
    c0 = corners[0]
    e = np.column_stack([corners[1] - c0, corners[2] - c0])  # (3, 2)
    scale = np.diag(axes)

    def point(uv: np.ndarray) -> np.ndarray:
        x = c0 + uv @ e.T
        return (x / np.linalg.norm(x, axis=1, keepdims=True)) @ scale

    def jacobian(uv: np.ndarray) -> np.ndarray:
        x = c0 + uv @ e.T
        nx = np.linalg.norm(x, axis=1)
        p = x / nx[:, None]
        proj = (np.eye(3)[None] - p[:, :, None] * p[:, None, :]) / nx[:, None, None]  # d(x/|x|)/dx
        return np.einsum("ij,njk,ka->nia", scale, proj, e)

    return SurfaceMap(point, jacobian, name=name)


def ellipsoid_surface(
    a: float = 1.0, b: float = 1.0, c: float = 1.0, *, h: float | None = None, resolution: int | None = None
) -> ParametricSurface:
    """Ellipsoid with semi-axes a, b, c: the 20 faces of an icosahedron projected radially, then scaled.

    Each face is a patch subdivided into ``resolution²`` triangles (default 6),
    so the default P1 mesh has 362 vertices; the patches are glued along
    their edges and at the 12 icosahedron vertices.
    """
    axes = np.array([a, b, c], dtype=float)
    if not np.all(axes > 0):
        raise ShapeSpecError(f"ellipsoid semi-axes must be positive, got {axes.tolist()}")
    n = divisions(1.1 * axes.max(), h, resolution, 6, "ellipsoid")
    verts, faces = icosahedron()
    uv, cells = triangle_subdivision(n)
    name = f"ellipsoid:a={a},b={b},c={c}"
    patches = tuple(
        ParametricPatch(uv, cells, _projected_face_map(verts[f], axes, f"{name}/face{i}")) for i, f in enumerate(faces)
    )
    area = 4 * math.pi * a * a if a == b == c else None
    return ParametricSurface(patches, source=f"{name},resolution={n}", exact_area=area)


def sphere_surface(radius: float = 1.0, *, h: float | None = None, resolution: int | None = None) -> ParametricSurface:
    """The round sphere of ``radius``: 20 radially projected icosahedron faces, each subdivided ``resolution²``."""
    if not radius > 0:
        raise ShapeSpecError(f"sphere radius must be positive, got {radius}")
    s = ellipsoid_surface(radius, radius, radius, h=h, resolution=resolution)
    n = s.source.rsplit("resolution=", 1)[1]
    return ParametricSurface(
        s.patches, source=f"sphere:radius={radius},resolution={n}", exact_area=4 * math.pi * radius**2
    )


def torus_surface(
    R: float = 2.0,
    r: float = 1.0,
    *,
    h: float | None = None,
    resolution: int | None = None,
) -> ParametricSurface:
    """Torus of revolution on the periodic parameter square ``[0, 2π]²``.

    ``resolution`` is the number of divisions around the tube (default 12);
    the long way gets proportionally more.
    """
    if not R > r > 0:
        raise ShapeSpecError(f"a torus needs R > r > 0, got R={R}, r={r}")
    nv = max(3, divisions(2 * math.pi * r, h, resolution, 12, "torus"))
    nu = max(3, round(nv * R / r))
    uv, cells = grid_triangulation(np.linspace(0, 2 * math.pi, nu + 1), np.linspace(0, 2 * math.pi, nv + 1))

    def point(q: np.ndarray) -> np.ndarray:
        u, v = q[:, 0], q[:, 1]
        return np.column_stack([(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)])

    def jacobian(q: np.ndarray) -> np.ndarray:
        u, v = q[:, 0], q[:, 1]
        rho = R + r * np.cos(v)
        du = np.column_stack([-rho * np.sin(u), rho * np.cos(u), np.zeros(len(u))])
        dv = np.column_stack([-r * np.sin(v) * np.cos(u), -r * np.sin(v) * np.sin(u), r * np.cos(v)])
        return np.stack([du, dv], axis=2)

    name = f"torus:R={R},r={r}"
    return ParametricSurface.single(
        uv,
        cells,
        SurfaceMap(point, jacobian, name=name),
        source=f"{name},resolution={nv}",
        exact_area=4 * math.pi**2 * R * r,
    )


def cylinder_surface(
    radius: float = 1.0, height: float = 2.0, *, h: float | None = None, resolution: int | None = None
) -> ParametricSurface:
    """Open cylinder (no caps): periodic in the angle, boundary circles at z = 0 and z = height.

    Exact spectrum: ``m²/radius² + (nπ/height)²`` (m ≥ 0, double for m > 0; n ≥ 1 Dirichlet, n ≥ 0 Neumann).
    ``resolution`` is the number of divisions around (default 16).
    """
    if not (radius > 0 and height > 0):
        raise ShapeSpecError(f"cylinder radius and height must be positive, got {radius}, {height}")
    nu = max(3, divisions(2 * math.pi * radius, h, resolution, 16, "cylinder"))
    nz = max(1, round(nu * height / (2 * math.pi * radius)))
    uv, cells = grid_triangulation(np.linspace(0, 2 * math.pi, nu + 1), np.linspace(0, height, nz + 1))

    def point(q: np.ndarray) -> np.ndarray:
        return np.column_stack([radius * np.cos(q[:, 0]), radius * np.sin(q[:, 0]), q[:, 1]])

    def jacobian(q: np.ndarray) -> np.ndarray:
        z = np.zeros(len(q))
        du = np.column_stack([-radius * np.sin(q[:, 0]), radius * np.cos(q[:, 0]), z])
        dz = np.column_stack([z, z, np.ones(len(q))])
        return np.stack([du, dz], axis=2)

    name = f"cylinder:radius={radius},height={height}"
    return ParametricSurface.single(
        uv,
        cells,
        SurfaceMap(point, jacobian, name=name),
        source=f"{name},resolution={nu}",
        exact_area=2 * math.pi * radius * height,
    )


def disk_surface(radius: float = 1.0, *, h: float | None = None, resolution: int | None = None) -> ParametricSurface:
    """Flat disk in polar parameters ``(ρ, θ) ∈ [0, radius] × [0, 2π]``: exact round boundary.

    The edge ρ = 0 collapses to the centre and θ = 0, 2π are glued (the
    paper's disk "parameter space glued to itself").  ``resolution`` is the
    number of rings (default 8); there are ``4 · rings`` sectors.
    """
    if not radius > 0:
        raise ShapeSpecError(f"disk radius must be positive, got {radius}")
    nr = divisions(radius, h, resolution, 8, "disk")
    uv, cells = grid_triangulation(np.linspace(0, radius, nr + 1), np.linspace(0, 2 * math.pi, 4 * nr + 1))

    def point(q: np.ndarray) -> np.ndarray:
        return np.column_stack([q[:, 0] * np.cos(q[:, 1]), q[:, 0] * np.sin(q[:, 1]), np.zeros(len(q))])

    def jacobian(q: np.ndarray) -> np.ndarray:
        rho, t = q[:, 0], q[:, 1]
        z = np.zeros(len(q))
        dr = np.column_stack([np.cos(t), np.sin(t), z])
        dt = np.column_stack([-rho * np.sin(t), rho * np.cos(t), z])
        return np.stack([dr, dt], axis=2)

    name = f"disk:radius={radius}"
    return ParametricSurface.single(
        uv,
        cells,
        SurfaceMap(point, jacobian, name=name),
        source=f"{name},resolution={nr}",
        exact_area=math.pi * radius**2,
    )


def spherical_cap_surface(
    radius: float = 1.0, angle: float = math.pi / 2, *, h: float | None = None, resolution: int | None = None
) -> ParametricSurface:
    """Spherical cap of polar angle ``angle`` (π/2: the hemisphere), in polar parameters ``(θ, φ)``.

    ``θ ∈ [0, angle]`` (the pole θ = 0 collapses to one point), ``φ ∈ [0, 2π]``
    periodic; the boundary circle θ = angle is exact.  ``resolution`` is the
    number of rings (default 8), with ``4 · rings`` sectors.
    """
    if not (radius > 0 and 0 < angle < math.pi):
        raise ShapeSpecError(f"a spherical cap needs radius > 0 and 0 < angle < π, got {radius}, {angle}")
    nr = divisions(radius * angle, h, resolution, 8, "spherical cap")
    uv, cells = grid_triangulation(np.linspace(0, angle, nr + 1), np.linspace(0, 2 * math.pi, 4 * nr + 1))

    def point(q: np.ndarray) -> np.ndarray:
        t, f = q[:, 0], q[:, 1]
        return radius * np.column_stack([np.sin(t) * np.cos(f), np.sin(t) * np.sin(f), np.cos(t)])

    def jacobian(q: np.ndarray) -> np.ndarray:
        t, f = q[:, 0], q[:, 1]
        dt = radius * np.column_stack([np.cos(t) * np.cos(f), np.cos(t) * np.sin(f), -np.sin(t)])
        df = radius * np.column_stack([-np.sin(t) * np.sin(f), np.sin(t) * np.cos(f), np.zeros(len(t))])
        return np.stack([dt, df], axis=2)

    name = f"cap:radius={radius},angle={angle}"
    area = 2 * math.pi * radius**2 * (1 - math.cos(angle))
    return ParametricSurface.single(
        uv, cells, SurfaceMap(point, jacobian, name=name), source=f"{name},resolution={nr}", exact_area=area
    )


def hemisphere_surface(
    radius: float = 1.0, *, h: float | None = None, resolution: int | None = None
) -> ParametricSurface:
    """Hemisphere (cap of polar angle π/2).

    Exact spectrum: ``l(l+1)/r²`` with the modes ``Y_l^m`` odd about the
    equator (``l + m`` odd, ``l`` copies) for Dirichlet and even (``l + m`` even,
    ``l + 1`` copies) for Neumann.
    """
    s = spherical_cap_surface(radius, math.pi / 2, h=h, resolution=resolution)
    n = s.source.rsplit("resolution=", 1)[1]
    return ParametricSurface(s.patches, source=f"hemisphere:radius={radius},resolution={n}", exact_area=s.exact_area)


def annulus_surface(
    a: float = 0.5, b: float = 1.0, *, h: float | None = None, resolution: int | None = None
) -> ParametricSurface:
    """Flat annulus ``a ≤ |x| ≤ b`` in polar parameters, θ periodic; both boundary circles exact.

    ``resolution`` is the number of radial divisions (default 6); sectors are
    chosen so that cells are about square at the mean radius.
    """
    if not 0 < a < b:
        raise ShapeSpecError(f"an annulus needs 0 < a < b, got a={a}, b={b}")
    nr = divisions(b - a, h, resolution, 6, "annulus")
    nt = max(6, round(nr * math.pi * (a + b) / (b - a)))
    uv, cells = grid_triangulation(np.linspace(a, b, nr + 1), np.linspace(0, 2 * math.pi, nt + 1))
    disk = disk_surface(b, resolution=1).patches[0].surface  # the same polar map
    name = f"annulus:a={a},b={b}"
    return ParametricSurface.single(
        uv,
        cells,
        SurfaceMap(disk.point, disk.jacobian, name=name),
        source=f"{name},resolution={nr}",
        exact_area=math.pi * (b * b - a * a),
    )
