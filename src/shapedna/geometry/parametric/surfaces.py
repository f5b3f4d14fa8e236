"""Built-in surfaces with exact geometry (parametrized, no geometric discretization error).

Each builder returns a :class:`~shapedna.geometry.parametric.ParametricSurface`
whose parameter triangulation is glued where the map identifies points: the
torus is periodic in both directions, the cylinder in one, the polar disk
has its centre collapsed to one point, and the sphere is, by default, twenty
radially projected icosahedron faces glued along their edges (see
:data:`SPHERE_MAPS` for the others).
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
    "SPHERE_MAPS",
    "annulus_surface",
    "cylinder_surface",
    "disk_surface",
    "ellipsoid_surface",
    "hemisphere_surface",
    "sphere_surface",
    "spherical_cap_surface",
    "torus_surface",
]


#: The parametrizations of the sphere and the ellipsoid (their ``map=``); see :func:`ellipsoid_surface`.
SPHERE_MAPS = ("gnomonic", "slerp", "latlon")


def _radial_jacobian(x: np.ndarray, dx: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Jacobian ``(N, 3, 2)`` of ``A · x/|x|``, ``A = diag(axes)``, from ``x`` ``(N, 3)`` and ``∂x/∂(u, v)``."""
    nx = np.linalg.norm(x, axis=1)
    p = x / nx[:, None]
    proj = (np.eye(3)[None] - p[:, :, None] * p[:, None, :]) / nx[:, None, None]  # d(x/|x|)/dx
    return axes[:, None] * np.einsum("nij,nja->nia", proj, dx)


def _projected_face_map(corners: np.ndarray, axes: np.ndarray, name: str) -> SurfaceMap:
    """``(u, v) ↦ A · x/|x|`` with ``x = c₀ + u (c₁ − c₀) + v (c₂ − c₀)`` on a flat icosahedron face (gnomonic)."""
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


def _slerp_face_map(corners: np.ndarray, axes: np.ndarray, name: str) -> SurfaceMap:
    """``(u, v) ↦ A · x/|x|`` with ``x = Σᵢ sin(Θ bᵢ) cᵢ``, ``b = (1 − u − v, u, v)``, ``Θ`` the edge's angle.

    On an edge (one ``bᵢ = 0``) this is spherical linear interpolation: the edge is
    its great-circle arc at uniform speed, the same from both faces, so the faces
    glue.  Inside, the cells are far more even than the gnomonic projection's.
    """
    c = np.asarray(corners, dtype=float)  # rows: unit corner vectors
    theta = float(np.arccos(np.clip(c[0] @ c[1], -1.0, 1.0)))

    def bary(uv: np.ndarray) -> np.ndarray:
        return np.column_stack([1 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]])

    def point(uv: np.ndarray) -> np.ndarray:
        x = np.sin(theta * bary(uv)) @ c
        return x / np.linalg.norm(x, axis=1, keepdims=True) * axes

    def jacobian(uv: np.ndarray) -> np.ndarray:
        b = bary(uv)
        w = theta * np.cos(theta * b)  # d sin(Θ bᵢ)/d bᵢ
        x = np.sin(theta * b) @ c
        dx = np.stack([w[:, 1:2] * c[1] - w[:, 0:1] * c[0], w[:, 2:3] * c[2] - w[:, 0:1] * c[0]], axis=2)
        return _radial_jacobian(x, dx, axes)

    return SurfaceMap(point, jacobian, name=name)


def _latlon_map(axes: np.ndarray, name: str) -> SurfaceMap:
    """``(θ, φ) ↦ A · (sin θ cos φ, sin θ sin φ, cos θ)`` on ``[0, π] × [0, 2π]``."""

    def point(q: np.ndarray) -> np.ndarray:
        t, f = q[:, 0], q[:, 1]
        return np.column_stack([np.sin(t) * np.cos(f), np.sin(t) * np.sin(f), np.cos(t)]) * axes

    def jacobian(q: np.ndarray) -> np.ndarray:
        t, f = q[:, 0], q[:, 1]
        dt = np.column_stack([np.cos(t) * np.cos(f), np.cos(t) * np.sin(f), -np.sin(t)])
        df = np.column_stack([-np.sin(t) * np.sin(f), np.sin(t) * np.cos(f), np.zeros(len(t))])
        return np.stack([dt, df], axis=2) * axes[None, :, None]

    return SurfaceMap(point, jacobian, name=name)


def _ellipsoid_patches(
    axes: np.ndarray, name: str, map: str, aspect: float, h: float | None, resolution: int | None, what: str
) -> tuple[tuple[ParametricPatch, ...], str]:
    """The patches of the map, and what the shape's ``source`` adds after ``name`` (``what``: the shape, for
    messages)."""
    if map not in SPHERE_MAPS:
        raise ShapeSpecError(f"unknown sphere map {map!r}; the maps are: {', '.join(SPHERE_MAPS)}")
    if map != "latlon" and aspect != 2.0:
        raise ShapeSpecError(f"aspect sets the columns of map=latlon only, not of map={map}")
    if map == "latlon":
        if not aspect > 0:
            raise ShapeSpecError(f"latlon aspect (columns per row) must be positive, got {aspect}")
        rows = divisions(math.pi * axes.max(), h, resolution, 12, what)
        if rows < 2:
            raise ShapeSpecError(f"{what}: map=latlon needs at least 2 rows between its poles, got resolution={rows}")
        cols = max(3, round(aspect * rows))
        uv, cells = grid_triangulation(np.linspace(0, math.pi, rows + 1), np.linspace(0, 2 * math.pi, cols + 1))
        patch = ParametricPatch(uv, cells, _latlon_map(axes, f"{name}/latlon"))
        return (patch,), f",map=latlon,aspect={aspect},resolution={rows}"
    n = divisions(1.1 * axes.max(), h, resolution, 6, what)
    verts, faces = icosahedron()
    uv, cells = triangle_subdivision(n)
    if map == "gnomonic":  # the original map: its names (and so content hashes) are unchanged
        maps = [_projected_face_map(verts[f], axes, f"{name}/face{i}") for i, f in enumerate(faces)]
        tail = ""
    else:
        maps = [_slerp_face_map(verts[f], axes, f"{name}/slerp-face{i}") for i, f in enumerate(faces)]
        tail = ",map=slerp"
    return tuple(ParametricPatch(uv, cells, m) for m in maps), f"{tail},resolution={n}"


def ellipsoid_surface(
    a: float = 1.0,
    b: float = 1.0,
    c: float = 1.0,
    map: str = "gnomonic",
    aspect: float = 2.0,
    *,
    h: float | None = None,
    resolution: int | None = None,
) -> ParametricSurface:
    """Ellipsoid with semi-axes a, b, c: a parametrized unit sphere, scaled.

    Parameters
    ----------
    a, b, c : float
        Semi-axes along x, y, z.
    map : {"gnomonic", "slerp", "latlon"}
        The sphere's parametrization (all exact; they differ in how evenly the
        cells cover the surface):

        ``"gnomonic"`` (default)
            The 20 faces of an icosahedron projected radially; each face is a patch
            subdivided into ``resolution²`` triangles (default 6: 362 vertices).
            Cells near the icosahedron's vertices have 1/1.74 the area of those at
            the face centres.
        ``"slerp"``
            The same 20 faces and triangles, each face mapped by spherical barycentric
            weights ``x ∝ Σ sin(Θ bᵢ) cᵢ`` (edges: uniform great-circle arcs): cell areas
            within a factor 1.18.  The same DOFs as ``"gnomonic"``; with P3 on the unit
            sphere the worst error of the first 121 eigenvalues is 6 % lower and that of
            λ₁₀₀ 12 % lower.  Use it for accuracy per DOF.
        ``"latlon"``
            Spherical coordinates ``(θ, φ)``, the two poles collapsed, φ periodic:
            ``resolution`` rows (default 12) and ``round(aspect · resolution)``
            columns.  With few columns (``aspect`` < 1) it resolves the modes of low
            ``|m|`` about the z axis — and so the lowest eigenvalue of each cluster
            ``l(l+1)`` — far better than the rest: with P3 and ``aspect=0.8``, λ₁₀₀ = 110
            to 1.7e-5 at 5,282 DOFs while its cluster's worst member is off by 4e-3,
            45× the icosahedral maps' per DOF.  Use it for axisymmetric problems or to compare
            with tensor-grid (NURBS) sphere results; not as a general sphere.
    aspect : float
        Columns per row of ``map="latlon"`` (2: square cells at the equator).
    h, resolution : optional
        Mesh size: ``resolution`` subdivisions per icosahedron face, or rows of ``"latlon"``.
    """
    axes = np.array([a, b, c], dtype=float)
    if not np.all(axes > 0):
        raise ShapeSpecError(f"ellipsoid semi-axes must be positive, got {axes.tolist()}")
    name = f"ellipsoid:a={a},b={b},c={c}"
    patches, tail = _ellipsoid_patches(axes, name, map, aspect, h, resolution, "ellipsoid")
    area = 4 * math.pi * a * a if a == b == c else None
    return ParametricSurface(patches, source=f"{name}{tail}", exact_area=area)


def sphere_surface(
    radius: float = 1.0,
    map: str = "gnomonic",
    aspect: float = 2.0,
    *,
    h: float | None = None,
    resolution: int | None = None,
) -> ParametricSurface:
    """The round sphere of ``radius``; ``map`` and ``aspect`` as for :func:`ellipsoid_surface`.

    By default 20 radially projected icosahedron faces, each subdivided ``resolution²``;
    ``map="slerp"`` has more even cells on the same triangles (better per DOF),
    ``map="latlon"`` is a pole-collapsed latitude–longitude grid.
    """
    if not radius > 0:
        raise ShapeSpecError(f"sphere radius must be positive, got {radius}")
    axes = np.full(3, float(radius))
    name = f"ellipsoid:a={radius},b={radius},c={radius}"  # the maps' names, as the ellipsoid's
    patches, tail = _ellipsoid_patches(axes, name, map, aspect, h, resolution, "sphere")
    return ParametricSurface(patches, source=f"sphere:radius={radius}{tail}", exact_area=4 * math.pi * radius**2)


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
