"""Built-in solids with exact geometry: the ball, the solid cylinder and the spherical shell.

Each is one :class:`~shapedna.geometry.parametric.ParametricSolid` patch: a
Kuhn tetrahedrization of a cube (or of a cube with a cubical hole) in
parameter space and a map onto the body with an analytic 3×3 Jacobian.

The maps are *cubed-sphere* blends, not polar maps, so that no tetrahedron
collapses and the eigenvalue error keeps its ``h^(2p)`` rate: with
``s = ‖ξ‖∞`` and the direction ``d = ξ/s`` on the unit cube's surface,

* an inner cube ``s ≤ a`` is scaled affinely, ``x = (c/a) ξ`` (ball, cylinder);
* outside it, ``x = (1 − t) P_in(d) + t R u(d)`` with ``t = (s − a)/(1 − a)``,
  where ``u(d) = w/|w|``, ``w = tan(π d/4)`` (componentwise: the equal-angle
  cubed sphere) is the point of the unit sphere, and ``P_in`` is the inner
  cube's face (``c d``) for the ball or the inner sphere (``r u``) for the shell.

The map is smooth on each of the pieces ``s ≤ a`` and ``|ξ_k| = s`` (one for
each signed axis k); the Kuhn grid (:func:`~shapedna.geometry.meshing.grids.kuhn_grid`)
respects the planes ``|ξ_i| = |ξ_j|`` and ``s = a``, so every tetrahedron lies
in one piece and sees a smooth map.  The cylinder applies the 2-D version of
the map to (x, y) and keeps z.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import ShapeSpecError
from ..mesh.tet import TetMesh
from ..meshing.grids import kuhn_grid
from ..meshing.sizing import divisions
from .maps import ParametricPatch, SolidMap
from .shape import ParametricSolid

__all__ = ["ball_solid", "shell_solid", "solid_cylinder", "square_to_disk", "straight_tet_mesh"]

#: Half-width of the inner cube of the ball (cylinder) as a fraction of the radius.
INNER_FRACTION = 0.3
#: Half-width of the inner cube in parameter space: the grid has as many divisions inside it as outside.
INNER_PARAMETER = 0.5


def square_to_disk(
    xi: np.ndarray, *, a: float, radius: float, inner: float, round_inner: bool, jacobian: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """The cubed-sphere map of ``[-1, 1]^m`` (m = 2 or 3) onto the ball of ``radius``, and its Jacobian.

    Parameters
    ----------
    xi : (N, m) array
        Parameter points; ``s = ‖ξ‖∞``.
    a : float
        Parameter half-width of the inner cube (0 < a < 1).
    radius : float
        Outer radius.
    inner : float
        ``round_inner=False``: physical half-width ``c`` of the inner cube,
        mapped affinely; ``True``: radius of the inner sphere (the shell;
        points with ``s < a`` are outside the domain).
    round_inner : bool
    jacobian : bool
        Also compute the Jacobian (else None is returned for it).

    Returns
    -------
    x : (N, m) array
    jac : (N, m, m) array or None
    """
    xi = np.asarray(xi, dtype=np.float64)
    n, m = xi.shape
    absx = np.abs(xi)
    k = np.argmax(absx, axis=1)
    rows = np.arange(n)
    s = absx[rows, k]
    sig = np.sign(xi[rows, k])
    ss = np.maximum(s, a)  # the outer formula is only used where s ≥ a
    d = xi / ss[:, None]
    w = np.tan(0.25 * np.pi * d)
    nw = np.linalg.norm(w, axis=1)
    nw[nw == 0] = 1.0  # only at the centre of the inner cube, where the outer formula is not used
    u = w / nw[:, None]
    t = (s - a) / (1.0 - a)
    p_in = inner * (u if round_inner else d)
    x = (1 - t)[:, None] * p_in + (t * radius)[:, None] * u
    core = s <= a if not round_inner else np.zeros(n, dtype=bool)
    x[core] = (inner / a) * xi[core]
    if not jacobian:
        return x, None
    # J = (R u − P_in) ⊗ ∂t/∂ξ + (1 − t) ∂P_in/∂ξ + t R ∂u/∂ξ, with ∂s/∂ξ = σ e_k and
    #   ∂d/∂ξ = (I − d ⊗ σe_k)/s,   ∂u/∂ξ = [diag(w') − u ⊗ (u∘w') − g ⊗ σe_k] / (|w| s),
    #   w' = (π/4) sec²(π d/4),  g = w'∘d − u (u · w'∘d)   (all rank-one updates of diagonals)
    dw = 0.25 * np.pi / np.cos(0.25 * np.pi * d) ** 2
    wd = dw * d
    g = wd - u * np.sum(u * wd, axis=1, keepdims=True)
    scale_u = t * radius / (nw * ss)
    if round_inner:
        scale_u = scale_u + (1 - t) * inner / (nw * ss)
    jac = np.zeros((n, m, m))
    diag = np.arange(m)
    jac[:, diag, diag] = scale_u[:, None] * dw
    jac -= (scale_u[:, None] * u)[:, :, None] * (u * dw)[:, None, :]
    # the columns along σe_k: −scale_u g (from ∂u), −(1−t) c d / s (from ∂d), (R u − P_in)/(1 − a) (from ∂t)
    col = -scale_u[:, None] * g + (radius * u - p_in) / (1.0 - a)
    if not round_inner:
        jac[:, diag, diag] += ((1 - t) * inner / ss)[:, None]
        col -= ((1 - t) * inner / ss)[:, None] * d
    jac[rows, :, k] += sig[:, None] * col
    jac[core] = (inner / a) * np.eye(m)
    return x, jac


def _symmetric_axis(n_inner: int, n_outer: int, a: float) -> np.ndarray:
    """Grid lines of ``[-1, 1]``: ``n_inner`` divisions of ``[0, a]``, ``n_outer`` of ``[a, 1]``, mirrored."""
    half = np.concatenate([np.linspace(0.0, a, n_inner + 1), np.linspace(a, 1.0, n_outer + 1)[1:]])
    return np.concatenate([-half[:0:-1], half])


def _check_positive(what: str, **values: float) -> None:
    bad = {k: v for k, v in values.items() if not v > 0}
    if bad:
        raise ShapeSpecError(f"{what}: {', '.join(f'{k}={v}' for k, v in bad.items())} must be positive")


def ball_solid(radius: float = 1.0, *, h: float | None = None, resolution: int | None = None) -> ParametricSolid:
    """The solid ball of ``radius``: an inner cube and six curved cubed-sphere blocks, exact boundary.

    ``resolution`` n is the number of grid divisions of the inner cube's
    half-width and of the curved layer (default 2; ``384 n³`` tetrahedra,
    edges about ``radius / (2n)``); with ``h`` it is ``⌈radius / (2h)⌉``.  Dirichlet eigenvalues: squared zeros of the
    spherical Bessel functions ``j_l``, multiplicity ``2l + 1``.
    """
    _check_positive("ball", radius=radius)
    n = divisions(radius / 2, h, resolution, 2, "ball")
    a, c = INNER_PARAMETER, INNER_FRACTION * radius
    axis = _symmetric_axis(n, n, a)
    pts, cells = kuhn_grid(axis, axis, axis)

    def point(q: np.ndarray) -> np.ndarray:
        return square_to_disk(q, a=a, radius=radius, inner=c, round_inner=False, jacobian=False)[0]

    def jacobian(q: np.ndarray) -> np.ndarray:
        return square_to_disk(q, a=a, radius=radius, inner=c, round_inner=False)[1]

    name = f"ball:radius={radius}"
    smap = SolidMap(point, jacobian, name=name)
    return ParametricSolid(
        (ParametricPatch(pts, cells, smap),),
        source=f"{name},resolution={n}",
        exact_volume=4 / 3 * math.pi * radius**3,
    )


def solid_cylinder(
    radius: float = 1.0, height: float = 2.0, *, h: float | None = None, resolution: int | None = None
) -> ParametricSolid:
    """The solid circular cylinder ``x² + y² ≤ radius², 0 ≤ z ≤ height`` with exact round side.

    The cross-section is the 2-D cubed-disk map (an inner square and four
    curved blocks); ``resolution`` n divisions of the inner square's
    half-width and of the curved layer (default 2), layers in z of about the
    same size (``radius / (2n)``).  Eigenvalues: those of
    the disk plus ``(nπ/height)²`` (n ≥ 1 Dirichlet, n ≥ 0 Neumann).
    """
    _check_positive("solid cylinder", radius=radius, height=height)
    n = divisions(radius / 2, h, resolution, 2, "solid cylinder")
    a, c = INNER_PARAMETER, INNER_FRACTION * radius
    axis = _symmetric_axis(n, n, a)
    nz = max(1, round(height / (radius / (2 * n))))
    pts, cells = kuhn_grid(axis, axis, np.linspace(0.0, height, nz + 1))

    def point(q: np.ndarray) -> np.ndarray:
        xy, _ = square_to_disk(q[:, :2], a=a, radius=radius, inner=c, round_inner=False, jacobian=False)
        return np.column_stack([xy, q[:, 2]])

    def jacobian(q: np.ndarray) -> np.ndarray:
        jac = np.zeros((len(q), 3, 3))
        jac[:, :2, :2] = square_to_disk(q[:, :2], a=a, radius=radius, inner=c, round_inner=False)[1]
        jac[:, 2, 2] = 1.0
        return jac

    name = f"solid-cylinder:radius={radius},height={height}"
    smap = SolidMap(point, jacobian, name=name)
    return ParametricSolid(
        (ParametricPatch(pts, cells, smap),),
        source=f"{name},resolution={n}",
        exact_volume=math.pi * radius**2 * height,
    )


def shell_solid(
    a: float = 0.5, b: float = 1.0, *, h: float | None = None, resolution: int | None = None
) -> ParametricSolid:
    """The spherical shell ``a ≤ |x| ≤ b``: six cubed-sphere blocks between the two exact spheres.

    ``resolution`` is the number of radial layers (default 4); the tangential
    divisions are chosen so that cells are about as wide as they are thick
    at the inner sphere.
    """
    _check_positive("shell", a=a, b=b)
    if not a < b:
        raise ShapeSpecError(f"a spherical shell needs a < b, got a={a}, b={b}")
    n_r = divisions(b - a, h, resolution, 4, "shell")
    n_in = max(1, round(n_r * a / (b - a)))
    ap = n_in / (n_in + n_r)
    axis = _symmetric_axis(n_in, n_r, ap)
    pts, cells = kuhn_grid(axis, axis, axis)
    centre = pts[cells].mean(axis=1)
    cells = cells[np.max(np.abs(centre), axis=1) > ap]  # drop the cubical hole
    used = np.unique(cells)
    remap = np.full(len(pts), -1, dtype=np.intp)
    remap[used] = np.arange(len(used))
    pts, cells = pts[used], remap[cells]

    def point(q: np.ndarray) -> np.ndarray:
        return square_to_disk(q, a=ap, radius=b, inner=a, round_inner=True, jacobian=False)[0]

    def jacobian(q: np.ndarray) -> np.ndarray:
        return square_to_disk(q, a=ap, radius=b, inner=a, round_inner=True)[1]

    name = f"shell:a={a},b={b}"
    smap = SolidMap(point, jacobian, name=name)
    return ParametricSolid(
        (ParametricPatch(pts, cells, smap),),
        source=f"{name},resolution={n_r}",
        exact_volume=4 / 3 * math.pi * (b**3 - a**3),
    )


def straight_tet_mesh(solid: ParametricSolid) -> TetMesh:
    """The straight-sided tetrahedral mesh through the images of the parameter vertices of ``solid``.

    Only for single-patch solids without collapsed cells (the built-in
    ones): its boundary vertices lie on the true boundary, so it is the
    starting point of an isoparametric mesh.
    """
    if len(solid.patches) != 1:
        raise ValueError("straight_tet_mesh handles single-patch solids")
    patch = solid.patches[0]
    return TetMesh(patch.surface.evaluate(patch.uv)[0], patch.cells, source=f"{solid.source} (straight)")
