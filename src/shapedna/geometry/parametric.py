"""Parametrized surfaces: a triangulated parameter domain and a map into R³.

The finite elements live on the parameter triangles and every integral is
evaluated on the true surface through the map and its first fundamental
form, so the geometry carries no discretization error.  A surface may
consist of several patches; where patches (or the two sides of one patch)
map to the same points — a periodic seam, a pole, a shared edge of two
patches — the degrees of freedom are glued (see
:func:`shapedna.fem.dofmap.build_dofmap_by_position`).
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import DegenerateMeshError, EmptyMeshError, MeshError

__all__ = ["ParametricPatch", "ParametricSurface", "SurfaceMap", "numerical_jacobian"]

logger = logging.getLogger(__name__)

PointFn = Callable[[np.ndarray], np.ndarray]


def numerical_jacobian(point: PointFn, uv: np.ndarray, step: float) -> tuple[np.ndarray, float]:
    """Fourth-order central differences of ``point`` at ``uv`` ``(N, 2)``.

    Returns the Jacobian ``(N, 3, 2)`` and an error estimate: the largest
    difference to the second-order estimate with the same step, relative to
    the largest Jacobian entry.
    """
    jac = np.empty((len(uv), 3, 2))
    err = 0.0
    for a in range(2):
        e = np.zeros(2)
        e[a] = step
        f1p, f1m = point(uv + e), point(uv - e)
        f2p, f2m = point(uv + 2 * e), point(uv - 2 * e)
        d4 = (8 * (f1p - f1m) - (f2p - f2m)) / (12 * step)
        d2 = (f1p - f1m) / (2 * step)
        jac[:, :, a] = d4
        err = max(err, float(np.max(np.abs(d4 - d2))))
    scale = float(np.max(np.abs(jac))) or 1.0
    return jac, err / scale


@dataclass(frozen=True, eq=False)
class SurfaceMap:
    """A vectorized map ``φ: (N, 2) → (N, 3)`` with its Jacobian ``(N, 2) → (N, 3, 2)``.

    Parameters
    ----------
    point : callable
        ``φ(uv)``.
    jacobian : callable, optional
        ``∂φ/∂(u, v)``.  If omitted, fourth-order central differences with
        ``fd_step`` are used; :meth:`evaluate` then reports their estimated
        error through the log, and ``ParametricSurface`` records it.
    name : str
        Identifies the map in provenance (and in the content hash).
    fd_step : float
        Step of the numerical fallback, in parameter units.
    """

    point: PointFn
    jacobian: PointFn | None = None
    name: str = "map"
    fd_step: float = 1e-3

    def evaluate(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(N, 3)`` and Jacobians ``(N, 3, 2)`` at ``uv`` ``(N, 2)``."""
        uv = np.asarray(uv, dtype=np.float64)
        x = np.asarray(self.point(uv), dtype=np.float64)
        if self.jacobian is not None:
            jac = np.asarray(self.jacobian(uv), dtype=np.float64)
        else:
            jac, err = numerical_jacobian(self.point, uv, self.fd_step)
            if err > 1e-6:
                logger.warning("numerical Jacobian of %s has an estimated relative error %.1e", self.name, err)
        if x.shape != (len(uv), 3) or jac.shape != (len(uv), 3, 2):
            raise MeshError(
                f"surface map {self.name} must return points (N, 3) and Jacobians (N, 3, 2); "
                f"got {x.shape} and {jac.shape} for N = {len(uv)}"
            )
        return x, jac

    def check_jacobian(self, uv: np.ndarray, step: float | None = None) -> float:
        """Largest relative difference between the analytic and a numerical Jacobian at ``uv``.

        ``step`` defaults to ``fd_step``; use a small one (1e-5) for maps that are only piecewise
        smooth (splines), where wide stencils straddle knots.
        """
        if self.jacobian is None:
            return 0.0
        num, _ = numerical_jacobian(self.point, np.asarray(uv, float), step or self.fd_step)
        ana = np.asarray(self.jacobian(np.asarray(uv, float)))
        return float(np.max(np.abs(num - ana)) / (np.max(np.abs(ana)) or 1.0))


@dataclass(frozen=True, eq=False)
class ParametricPatch:
    """A triangulated parameter domain ``uv`` ``(n, 2)``, ``cells`` ``(m, 3)`` and its surface map."""

    uv: np.ndarray
    cells: np.ndarray
    surface: SurfaceMap

    def __post_init__(self) -> None:
        uv = np.array(self.uv, dtype=np.float64)
        cells = np.array(self.cells)
        if uv.ndim != 2 or uv.shape[1] != 2:
            raise MeshError(f"parameter points must have shape (n, 2), got {uv.shape}")
        if cells.size == 0 or len(uv) == 0:
            raise EmptyMeshError(f"patch of {self.surface.name} is empty")
        if cells.ndim != 2 or cells.shape[1] != 3 or not np.issubdtype(cells.dtype, np.integer):
            raise MeshError(f"patch cells must be an (m, 3) integer array, got {cells.shape} {cells.dtype}")
        if not np.isfinite(uv).all():
            raise MeshError(f"patch of {self.surface.name} has non-finite parameter coordinates")
        if cells.min() < 0 or cells.max() >= len(uv):
            raise MeshError(f"patch cell indices must lie in [0, {len(uv) - 1}]")
        p = uv[cells]
        e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        lmax2 = np.max([np.sum((p[:, i] - p[:, j]) ** 2, axis=1) for i, j in ((0, 1), (1, 2), (2, 0))], axis=0)
        bad = np.flatnonzero(~(2 * area > 1e-10 * lmax2))
        if len(bad):
            raise DegenerateMeshError(
                f"{len(bad)} parameter triangles of {self.surface.name} have zero area (first: {bad[0]})",
                cells=bad,
            )
        cells = cells.astype(np.intp)
        uv.setflags(write=False)
        cells.setflags(write=False)
        object.__setattr__(self, "uv", uv)
        object.__setattr__(self, "cells", cells)

    @property
    def n_cells(self) -> int:
        """Number of parameter triangles."""
        return len(self.cells)


@dataclass(frozen=True, eq=False)
class ParametricSurface:
    """A surface given by one or more parametrized patches (glued where they meet).

    Attributes
    ----------
    patches : tuple of ParametricPatch
    source : str
        Shape spec or description (provenance).
    exact_area : float or None
        The true area when the shape knows it (for reports and tests).
    notes : tuple of str
    """

    patches: tuple[ParametricPatch, ...]
    source: str = ""
    exact_area: float | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        patches = tuple(self.patches)
        if not patches:
            raise EmptyMeshError("a parametric surface needs at least one patch")
        object.__setattr__(self, "patches", patches)

    @classmethod
    def single(
        cls,
        uv: np.ndarray,
        cells: np.ndarray,
        surface: SurfaceMap,
        *,
        source: str = "",
        exact_area: float | None = None,
    ) -> ParametricSurface:
        """A surface of one patch."""
        return cls((ParametricPatch(uv, cells, surface),), source=source or surface.name, exact_area=exact_area)

    @property
    def n_cells(self) -> int:
        """Total number of parameter triangles."""
        return sum(p.n_cells for p in self.patches)

    def vertex_points(self) -> list[np.ndarray]:
        """Surface points of the parameter vertices, per patch."""
        return [p.surface.evaluate(p.uv)[0] for p in self.patches]

    def content_hash(self) -> str:
        """SHA-256 of the parameter triangulations and the map names."""
        h = hashlib.sha256()
        for p in self.patches:
            h.update(p.surface.name.encode())
            h.update(np.ascontiguousarray(p.uv).tobytes())
            h.update(np.ascontiguousarray(p.cells, dtype=np.int64).tobytes())
        return h.hexdigest()

    def transformed(self, matrix: np.ndarray | None = None, offset: Sequence[float] | None = None) -> ParametricSurface:
        """The surface moved by ``x ↦ M x + t`` (same parametrization)."""
        m = np.eye(3) if matrix is None else np.asarray(matrix, dtype=np.float64)
        t = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)

        def wrap(s: SurfaceMap) -> SurfaceMap:
            jac = None
            if s.jacobian is not None:
                sj = s.jacobian

                def jac(uv: np.ndarray, sj=sj) -> np.ndarray:
                    return np.einsum("ij,njk->nik", m, sj(uv))

            return SurfaceMap(lambda uv, sp=s.point: sp(uv) @ m.T + t, jac, name=f"{s.name}∘affine", fd_step=s.fd_step)

        patches = tuple(ParametricPatch(p.uv, p.cells, wrap(p.surface)) for p in self.patches)
        s2 = abs(np.linalg.det(m)) ** (2 / 3)
        similarity = np.allclose(m.T @ m, s2 * np.eye(3), rtol=1e-12, atol=1e-12 * s2)
        area = self.exact_area * s2 if self.exact_area is not None and similarity else None
        return ParametricSurface(patches, source=self.source, exact_area=area, notes=self.notes)
