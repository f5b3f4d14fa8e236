"""Built-in shapes, meshed on demand, and the ``NAME:key=value,...`` spec syntax.

Three kinds: exact surfaces (``sphere``, ``ellipsoid``, ``torus``, ``cylinder``,
``disk``; parametrized, see :mod:`shapedna.geometry.surfaces`), exact solids
(``ball``, ``solid-cylinder``, ``shell``; see :mod:`shapedna.geometry.solids`) and
straight-sided meshes (``icosphere``, ``torus-mesh``, ``polygon-disk``, and the
flat ``square`` and ``rectangle``, whose meshes are exact too).  The spectra
of the polyhedral ones converge to those of the smooth shapes only as the
mesh is refined, with an O(h²) geometric error whatever the element degree.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ShapeSpecError
from .mesh import TriangleMesh
from .parametric import ParametricSolid, ParametricSurface
from .sizing import divisions
from .surfaces import grid_triangulation
from .tetmesh import TetMesh
from .topology import unique_edges

__all__ = [
    "SHAPES",
    "ShapeInfo",
    "disk_mesh",
    "icosphere",
    "parse_shape_spec",
    "rectangle_mesh",
    "shape_from_spec",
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
    return TriangleMesh(uv, tris, source=f"rectangle:a={a},b={b},resolution={n_short}")


def square_mesh(a: float = 1.0, *, h: float | None = None, resolution: int | None = None) -> TriangleMesh:
    """Structured triangulation of the square ``[0, a]²``."""
    mesh = rectangle_mesh(a, a, h=h, resolution=resolution)
    n = divisions(a, h, resolution, 16)
    return TriangleMesh(mesh.points, mesh.cells, source=f"square:a={a},resolution={n}")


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


def _icosahedron() -> tuple[np.ndarray, np.ndarray]:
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
        v, f = _icosahedron()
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


def _ogrid_disk(radius: float = 1.0, *, h: float | None = None, resolution: int | None = None):
    from .ogrid import ogrid_disk

    return ogrid_disk(radius, h=h, resolution=resolution)


def _ogrid_cap(
    radius: float = 1.0, angle: float = math.pi / 2, *, h: float | None = None, resolution: int | None = None
):
    from .ogrid import ogrid_cap

    return ogrid_cap(radius, angle, h=h, resolution=resolution)


@dataclass(frozen=True)
class ShapeInfo:
    """A built-in shape: how to build it and what it is."""

    name: str
    builder: Callable[..., TriangleMesh | ParametricSurface | ParametricSolid | TetMesh]
    description: str

    @property
    def parameters(self) -> dict[str, float]:
        """Geometric parameters with defaults (``h`` and ``resolution`` are always accepted)."""
        sig = inspect.signature(self.builder)
        return {
            k: p.default
            for k, p in sig.parameters.items()
            if p.kind is p.POSITIONAL_OR_KEYWORD and p.default is not inspect.Parameter.empty
        }


def _box(a: float = 1.0, b: float = 1.0, c: float = 1.0, *, h: float | None = None, resolution: int | None = None):
    """Structured tetrahedral box; ``resolution`` divisions of the shortest side (default 6)."""
    from .tetmesh import box_tet_mesh

    if not (a > 0 and b > 0 and c > 0):
        raise ShapeSpecError(f"box sides must be positive, got {a}, {b}, {c}")
    n = divisions(min(a, b, c), h, resolution, 6, "box")
    return box_tet_mesh(a, b, c, n=n, source=f"box:a={a},b={b},c={c},resolution={n}")


def _cube(a: float = 1.0, *, h: float | None = None, resolution: int | None = None):
    """Structured tetrahedral cube."""
    return _box(a, a, a, h=h, resolution=resolution)


def _shapes() -> dict[str, ShapeInfo]:
    from . import solids, surfaces

    infos = (
        ShapeInfo(
            "sphere", surfaces.sphere_surface, "exact sphere (radius=1); resolution = subdivisions per icosahedron face"
        ),
        ShapeInfo("ellipsoid", surfaces.ellipsoid_surface, "exact ellipsoid with semi-axes (a=1, b=1, c=1)"),
        ShapeInfo("torus", surfaces.torus_surface, "exact torus of revolution (R=2, r=1)"),
        ShapeInfo(
            "cylinder", surfaces.cylinder_surface, "exact open cylinder (radius=1, height=2), boundary at both ends"
        ),
        ShapeInfo("disk", surfaces.disk_surface, "exact disk in polar parameters (radius=1); resolution = rings"),
        ShapeInfo("hemisphere", surfaces.hemisphere_surface, "exact hemisphere (radius=1), boundary at the equator"),
        ShapeInfo("cap", surfaces.spherical_cap_surface, "exact spherical cap (radius=1, angle=π/2 polar angle)"),
        ShapeInfo("disk-ogrid", _ogrid_disk, "exact disk on 5 smooth patches (radius=1), no singular centre"),
        ShapeInfo("cap-ogrid", _ogrid_cap, "exact spherical cap (radius=1, angle=π/2) on the O-grid, no singular pole"),
        ShapeInfo("annulus", surfaces.annulus_surface, "exact flat annulus a ≤ |x| ≤ b (a=0.5, b=1)"),
        ShapeInfo("square", square_mesh, "square [0,a]² (a=1), structured triangles"),
        ShapeInfo("rectangle", rectangle_mesh, "rectangle [0,a]×[0,b] (a=1, b=1)"),
        ShapeInfo("cube", _cube, "solid unit cube [0,a]³ (a=1), 6 tetrahedra per grid cell"),
        ShapeInfo("box", _box, "solid box [0,a]×[0,b]×[0,c] (a=1, b=1, c=1)"),
        ShapeInfo(
            "ball", solids.ball_solid, "exact solid ball (radius=1), cubed-sphere blocks; resolution = centre→surface"
        ),
        ShapeInfo(
            "solid-cylinder", solids.solid_cylinder, "exact solid cylinder (radius=1, height=2); resolution = axis→side"
        ),
        ShapeInfo("shell", solids.shell_solid, "exact spherical shell a ≤ |x| ≤ b (a=0.5, b=1); resolution = layers"),
        ShapeInfo("icosphere", icosphere, "polyhedral icosphere (radius=1); resolution = subdivision level"),
        ShapeInfo("torus-mesh", torus_mesh, "polyhedral torus of revolution (R=2, r=1)"),
        ShapeInfo("polygon-disk", disk_mesh, "polygonal disk (radius=1); resolution = rings"),
    )
    return {s.name: s for s in infos}


SHAPES: dict[str, ShapeInfo] = _shapes()


def parse_shape_spec(spec: str) -> tuple[str, dict[str, float]]:
    """Split ``"NAME:key=value,..."`` into the name and a parameter dict.

    Raises
    ------
    ShapeSpecError
        Unknown name, unknown key, or a value that is not a number.
    """
    name, _, rest = spec.partition(":")
    name = name.strip().lower()
    if name not in SHAPES:
        raise ShapeSpecError(f"unknown shape {name!r}; built-in shapes are: {', '.join(SHAPES)}")
    allowed = set(SHAPES[name].parameters) | {"h", "resolution"}
    params: dict[str, float] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq:
            raise ShapeSpecError(f"shape parameter {item!r} in {spec!r} must be written key=value")
        if key not in allowed:
            raise ShapeSpecError(f"shape {name!r} has no parameter {key!r}; it accepts: {', '.join(sorted(allowed))}")
        try:
            params[key] = int(value) if key == "resolution" else float(value)
        except ValueError:
            raise ShapeSpecError(f"parameter {key}={value!r} in {spec!r} is not a number") from None
    return name, params


def shape_from_spec(
    spec: str, *, h: float | None = None, resolution: int | None = None
) -> TriangleMesh | ParametricSurface | ParametricSolid | TetMesh:
    """Build a built-in shape from its spec; ``h``/``resolution`` apply unless the spec sets them."""
    name, params = parse_shape_spec(spec)
    params.setdefault("h", h)
    params.setdefault("resolution", resolution)
    return SHAPES[name].builder(**params)
