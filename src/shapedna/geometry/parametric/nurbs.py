"""Tensor-product B-spline and NURBS surface patches with exact first derivatives.

Own vectorized implementation (Cox–de Boor recursion over all basis functions
at once), knot insertion (Boehm) and degree elevation (via Bézier
decomposition) that leave the surface — the map itself — unchanged, affine
transforms of the control net, a random patch generator and a JSON format::

    {"degree": [pu, pv],
     "knots": [[u0, u1, ...], [v0, v1, ...]],
     "control_points": [[[x, y, z], ...], ...],   # nu × nv × 3
     "weights": [[w, ...], ...]}                    # optional (NURBS), nu × nv

Files of patches (this JSON, geomdl's, Rhino ``.3dm``) are read by
:mod:`shapedna.geometry.parametric.nurbs_files`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import NurbsError
from ..meshing.grids import grid_triangulation
from .maps import SurfaceMap
from .shape import ParametricSurface

__all__ = [
    "BSplineSurface",
    "bspline_basis",
    "random_bspline_patch",
]


def bspline_basis(knots: np.ndarray, degree: int, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All B-spline basis functions and their derivatives at ``t``.

    Parameters
    ----------
    knots : (n + degree + 1,) non-decreasing array
    degree : int
    t : (N,) parameters in ``[knots[degree], knots[n]]``

    Returns
    -------
    values, derivatives : (N, n) arrays
    """
    knots = np.asarray(knots, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    n = len(knots) - degree - 1
    lo, hi = knots[degree], knots[n]
    t = np.clip(t, lo, hi)
    # degree 0: the half-open span [k_i, k_{i+1}); the right end belongs to the last non-empty span
    left, right = knots[:-1], knots[1:]
    b = ((t[:, None] >= left) & (t[:, None] < right)).astype(np.float64)
    last = np.flatnonzero(right > left)[-1]
    b[t >= hi, :] = 0.0
    b[t >= hi, last] = 1.0

    def ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)

    prev = b
    for k in range(1, degree + 1):
        m = len(knots) - k - 1
        ki, kik = knots[:m], knots[k : k + m]
        ki1, kik1 = knots[1 : m + 1], knots[k + 1 : k + 1 + m]
        a1 = ratio(t[:, None] - ki, kik - ki)
        a2 = ratio(kik1 - t[:, None], kik1 - ki1)
        cur = a1 * prev[:, :m] + a2 * prev[:, 1 : m + 1]
        if k == degree:
            d1 = ratio(np.ones_like(kik), kik - ki) * degree
            d2 = ratio(np.ones_like(kik1), kik1 - ki1) * degree
            deriv = d1 * prev[:, :m] - d2 * prev[:, 1 : m + 1]
        prev = cur
    if degree == 0:
        return prev[:, :n], np.zeros((len(t), n))
    return prev[:, :n], deriv[:, :n]


def _check_knots(knots: np.ndarray, degree: int, n: int, name: str) -> np.ndarray:
    k = np.asarray(knots, dtype=np.float64)
    if k.ndim != 1 or len(k) != n + degree + 1:
        raise NurbsError(f"{name}: {n} control points of degree {degree} need {n + degree + 1} knots, got {len(k)}")
    if np.any(np.diff(k) < 0) or not np.all(np.isfinite(k)):
        raise NurbsError(f"{name}: knots must be finite and non-decreasing")
    if not k[n] > k[degree]:
        raise NurbsError(f"{name}: the parameter domain [k_p, k_n] is empty")
    return k


@dataclass(frozen=True, eq=False)
class BSplineSurface:
    """A tensor-product B-spline (or, with weights, NURBS) patch.

    Attributes
    ----------
    control_points : (nu, nv, 3) array
    knots_u, knots_v : 1-D arrays
    degree_u, degree_v : int
    weights : (nu, nv) array or None
    name : str
    """

    control_points: np.ndarray
    knots_u: np.ndarray
    knots_v: np.ndarray
    degree_u: int
    degree_v: int
    weights: np.ndarray | None = None
    name: str = "bspline"

    def __post_init__(self) -> None:
        cp = np.array(self.control_points, dtype=np.float64)
        if cp.ndim != 3 or cp.shape[2] != 3 or cp.shape[0] < 2 or cp.shape[1] < 2:
            raise NurbsError(f"control points must form an (nu ≥ 2, nv ≥ 2, 3) net, got {cp.shape}")
        if not np.all(np.isfinite(cp)):
            raise NurbsError("control points must be finite")
        nu, nv, _ = cp.shape
        for deg, n, d in ((self.degree_u, nu, "u"), (self.degree_v, nv, "v")):
            if not 1 <= int(deg) < n:
                raise NurbsError(f"degree in {d} must be between 1 and {n - 1} for {n} control points, got {deg}")
        ku = _check_knots(self.knots_u, int(self.degree_u), nu, "knots_u")
        kv = _check_knots(self.knots_v, int(self.degree_v), nv, "knots_v")
        w = None
        if self.weights is not None:
            w = np.array(self.weights, dtype=np.float64)
            if w.shape != (nu, nv) or not np.all(w > 0):
                raise NurbsError(f"weights must be positive with shape {(nu, nv)}, got {w.shape}")
        for name, val in (("control_points", cp), ("knots_u", ku), ("knots_v", kv), ("weights", w)):
            if val is not None:
                val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "degree_u", int(self.degree_u))
        object.__setattr__(self, "degree_v", int(self.degree_v))

    @property
    def domain(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Parameter ranges ``((u0, u1), (v0, v1))``."""
        nu, nv, _ = self.control_points.shape
        return (
            (float(self.knots_u[self.degree_u]), float(self.knots_u[nu])),
            (float(self.knots_v[self.degree_v]), float(self.knots_v[nv])),
        )

    def _homogeneous(self) -> np.ndarray:
        w = np.ones(self.control_points.shape[:2]) if self.weights is None else self.weights
        return np.concatenate([self.control_points * w[..., None], w[..., None]], axis=2)  # (nu, nv, 4)

    def evaluate(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(N, 3)`` and exact Jacobians ``(N, 3, 2)``."""
        uv = np.asarray(uv, dtype=np.float64)
        bu, du = bspline_basis(self.knots_u, self.degree_u, uv[:, 0])
        bv, dv = bspline_basis(self.knots_v, self.degree_v, uv[:, 1])
        h = self._homogeneous()
        # contract u first through BLAS (a three-operand einsum loops in C without it: ~10× slower)
        hu = np.tensordot(bu, h, axes=(1, 0))  # (N, nv, 4)
        s = np.einsum("nj,njc->nc", bv, hu)
        su = np.einsum("nj,njc->nc", bv, np.tensordot(du, h, axes=(1, 0)))
        sv = np.einsum("nj,njc->nc", dv, hu)
        w, wu, wv = s[:, 3:], su[:, 3:], sv[:, 3:]
        x = s[:, :3] / w
        ju = (su[:, :3] - x * wu) / w
        jv = (sv[:, :3] - x * wv) / w
        return x, np.stack([ju, jv], axis=2)

    def surface_map(self) -> SurfaceMap:
        """The patch as a :class:`SurfaceMap`.

        :meth:`SurfaceMap.evaluate` asks for the points and then the Jacobians
        at the same parameters; one evaluation gives both, so the last one is
        kept (with a copy of its parameters, compared by value).
        """
        last: list = [None, None]

        def both(uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            uv = np.asarray(uv, dtype=np.float64)
            if last[0] is None or last[0].shape != uv.shape or not np.array_equal(last[0], uv):
                last[0], last[1] = uv.copy(), self.evaluate(uv)
            return last[1]

        return SurfaceMap(lambda uv: both(uv)[0], lambda uv: both(uv)[1], name=self.name)

    def to_surface(self, resolution: int | None = None, *, h: float | None = None) -> ParametricSurface:
        """The patch as a :class:`ParametricSurface` for the FEM.

        With ``resolution``: a uniform ``resolution × resolution`` grid of the
        parameter domain.  Otherwise a surface-sensitive lattice with surface
        edges of about ``h`` (default: 1/12 of the longer side measured on the
        surface), see :func:`shapedna.geometry.parametric.lattice.surface_lattice`.
        """
        (u0, u1), (v0, v1) = self.domain
        if resolution is not None:
            uv, cells = grid_triangulation(np.linspace(u0, u1, resolution + 1), np.linspace(v0, v1, resolution + 1))
            return ParametricSurface.single(
                uv, cells, self.surface_map(), source=f"{self.name},resolution={resolution}"
            )
        from .lattice import surface_lattice

        if h is None:
            h = max(self.side_lengths()) / 12
        return surface_lattice(
            self.surface_map(),
            (u0, u1),
            (v0, v1),
            h,
            u_breaks=self.knots_u,
            v_breaks=self.knots_v,
            name=f"{self.name},h={h:.4g}",
        )

    def side_lengths(self) -> tuple[float, float]:
        """Surface lengths of the middle iso-lines in u and in v."""
        (u0, u1), (v0, v1) = self.domain
        t = np.linspace(0, 1, 65)
        lu = self.evaluate(np.column_stack([u0 + (u1 - u0) * t, np.full_like(t, (v0 + v1) / 2)]))[0]
        lv = self.evaluate(np.column_stack([np.full_like(t, (u0 + u1) / 2), v0 + (v1 - v0) * t]))[0]
        return float(np.linalg.norm(np.diff(lu, axis=0), axis=1).sum()), float(
            np.linalg.norm(np.diff(lv, axis=0), axis=1).sum()
        )

    def transformed(self, matrix: np.ndarray | None = None, offset: np.ndarray | None = None) -> BSplineSurface:
        """The patch with control points ``M p + t`` — exactly the transformed surface (affine invariance)."""
        cp = self.control_points
        if matrix is not None:
            cp = cp @ np.asarray(matrix, dtype=np.float64).T
        if offset is not None:
            cp = cp + np.asarray(offset, dtype=np.float64)
        return BSplineSurface(cp, self.knots_u, self.knots_v, self.degree_u, self.degree_v, self.weights, self.name)

    # -- representation changes that keep the map -------------------------
    def _rebuild(self, h: np.ndarray, ku, kv, pu, pv) -> BSplineSurface:
        w = h[..., 3]
        weights = None if self.weights is None else w
        return BSplineSurface(h[..., :3] / w[..., None], ku, kv, pu, pv, weights, self.name)

    def insert_knot(self, t: float, direction: int = 0) -> BSplineSurface:
        """Insert the knot ``t`` once in ``direction`` (0 = u, 1 = v), by Boehm's algorithm."""
        h = self._homogeneous()
        if direction == 1:
            h = h.transpose(1, 0, 2)
        knots, p = (self.knots_u, self.degree_u) if direction == 0 else (self.knots_v, self.degree_v)
        h2, k2 = _insert(h, knots, p, float(t))
        if direction == 1:
            return self._rebuild(h2.transpose(1, 0, 2), self.knots_u, k2, self.degree_u, self.degree_v)
        return self._rebuild(h2, k2, self.knots_v, self.degree_u, self.degree_v)

    def elevate_degree(self, direction: int = 0) -> BSplineSurface:
        """Raise the degree by one in ``direction``, keeping the surface (Bézier decomposition + elevation)."""
        h = self._homogeneous()
        if direction == 1:
            h = h.transpose(1, 0, 2)
        knots, p = (self.knots_u, self.degree_u) if direction == 0 else (self.knots_v, self.degree_v)
        h2, k2 = _elevate(h, knots, p)
        if direction == 1:
            return self._rebuild(h2.transpose(1, 0, 2), self.knots_u, k2, self.degree_u, self.degree_v + 1)
        return self._rebuild(h2, k2, self.knots_v, self.degree_u + 1, self.degree_v)

    # -- files ------------------------------------------------------------
    def to_json(self) -> dict:
        """The documented JSON form."""
        out = {
            "degree": [self.degree_u, self.degree_v],
            "knots": [self.knots_u.tolist(), self.knots_v.tolist()],
            "control_points": self.control_points.tolist(),
        }
        if self.weights is not None:
            out["weights"] = self.weights.tolist()
        return out


def _insert(h: np.ndarray, knots: np.ndarray, p: int, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Boehm insertion of ``t`` into the first index of control net ``h`` (n, m, 4)."""
    n = h.shape[0]
    k = int(np.searchsorted(knots, t, side="right") - 1)
    k = min(max(k, p), n - 1)
    out = np.empty((n + 1, *h.shape[1:]))
    out[: k - p + 1] = h[: k - p + 1]
    out[k + 1 :] = h[k:]
    for i in range(k - p + 1, k + 1):
        a = (t - knots[i]) / (knots[i + p] - knots[i])
        out[i] = (1 - a) * h[i - 1] + a * h[i]
    return out, np.insert(knots, k + 1, t)


def _elevate(h: np.ndarray, knots: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """Degree elevation along the first index: split into Bézier pieces, elevate each, join."""
    n = h.shape[0]
    lo, hi = knots[p], knots[n]
    breaks = np.unique(knots[(knots > lo) & (knots < hi)])
    for b in breaks:  # raise every interior knot to multiplicity p: Bézier segments
        while np.sum(np.isclose(knots, b, rtol=0, atol=1e-14 * max(1.0, abs(b)))) < p:
            h, knots = _insert(h, knots, p, float(b))
    segs = len(breaks) + 1
    # after decomposition the net is p·segs + 1 points; each Bézier segment shares its end point
    pieces = [h[s * p : s * p + p + 1] for s in range(segs)]
    q = p + 1
    new = []
    for s, seg in enumerate(pieces):
        el = np.empty((q + 1, *seg.shape[1:]))
        el[0], el[q] = seg[0], seg[p]
        for i in range(1, q):
            a = i / q
            el[i] = a * seg[i - 1] + (1 - a) * seg[i]
        new.append(el if s == 0 else el[1:])
    h2 = np.concatenate(new, axis=0)
    inner = np.repeat(breaks, q)
    k2 = np.concatenate([np.full(q + 1, lo), inner, np.full(q + 1, hi)])
    if not (np.isclose(knots[0], lo) and np.isclose(knots[-1], hi)):
        raise NurbsError("degree elevation needs clamped knot vectors (end knots of multiplicity p + 1)")
    return h2, k2


def random_bspline_patch(
    rng: np.random.Generator | int, n_u: int | None = None, n_v: int | None = None, *, height: float = 0.3
) -> BSplineSurface:
    """A random B-spline patch as in the paper's database experiment (3×3 to 6×6 control points).

    The control net is a jittered grid over the unit square with random
    heights, clamped uniform knots and degree ``min(3, n − 1)`` per direction,
    so the patch is a regular graph over its parameter square.
    """
    rng = np.random.default_rng(rng)
    n_u = int(rng.integers(3, 7)) if n_u is None else int(n_u)
    n_v = int(rng.integers(3, 7)) if n_v is None else int(n_v)
    gu, gv = np.meshgrid(np.linspace(0, 1, n_u), np.linspace(0, 1, n_v), indexing="ij")
    jitter = 0.15 / max(n_u, n_v)
    cp = np.stack(
        [
            gu + rng.uniform(-jitter, jitter, gu.shape),
            gv + rng.uniform(-jitter, jitter, gv.shape),
            rng.uniform(-height, height, gu.shape),
        ],
        axis=2,
    )

    def clamped(n: int, p: int) -> np.ndarray:
        return np.concatenate([np.zeros(p), np.linspace(0, 1, n - p + 1), np.ones(p)])

    pu, pv = min(3, n_u - 1), min(3, n_v - 1)
    return BSplineSurface(cp, clamped(n_u, pu), clamped(n_v, pv), pu, pv, name=f"random-bspline-{n_u}x{n_v}")
