r"""Maps of parameter domains into R³ and the patches they make.

A :class:`SurfaceMap` takes 2-D parameters to a surface (Jacobian 3×2), a
:class:`SolidMap` 3-D parameters to a solid (Jacobian 3×3); both are
:class:`ParametricMap`\ s, vectorized, with an analytic or a checked
numerical Jacobian.  A :class:`ParametricPatch` is a simplicial parameter
domain and its map; patches make the shapes of :mod:`.shape`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from math import factorial
from typing import ClassVar

import numpy as np

from ...errors import DegenerateMeshError, EmptyMeshError, MeshError

__all__ = ["ParametricMap", "ParametricPatch", "SolidMap", "SurfaceMap", "numerical_jacobian"]

logger = logging.getLogger(__name__)

PointFn = Callable[[np.ndarray], np.ndarray]
#: Maps are evaluated on at most this many points at a time.
EVALUATION_CHUNK = 32768


def numerical_jacobian(point: PointFn, uv: np.ndarray, step: float) -> tuple[np.ndarray, float]:
    """Fourth-order central differences of ``point`` at ``uv`` ``(N, d)``.

    Returns the Jacobian ``(N, 3, d)`` and an error estimate: the largest
    difference to the second-order estimate with the same step, relative to
    the largest Jacobian entry.
    """
    d = uv.shape[1]
    jac = np.empty((len(uv), 3, d))
    err = 0.0
    for a in range(d):
        e = np.zeros(d)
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
class ParametricMap:
    """A vectorized map ``φ: (N, d) → (N, 3)`` of a ``d``-dimensional parameter domain with its Jacobian.

    Use :class:`SurfaceMap` (d = 2) or :class:`SolidMap` (d = 3).

    Parameters
    ----------
    point : callable
        ``φ(uv)``.
    jacobian : callable, optional
        ``∂φ/∂(u, v)`` (``(N, 3, param_dim)``).  If omitted, fourth-order central differences with
        ``fd_step`` are used; :meth:`evaluate` then reports their estimated
        error through the log, and ``ParametricSurface`` records it.
    name : str
        Identifies the map in provenance (and in the content hash).
    fd_step : float
        Step of the numerical fallback, in parameter units.
    """

    #: Dimension of the parameter domain.
    param_dim: ClassVar[int]

    point: PointFn
    jacobian: PointFn | None = None
    name: str = "map"
    fd_step: float = 1e-3

    def evaluate(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(N, 3)`` and Jacobians ``(N, 3, param_dim)`` at ``uv`` ``(N, param_dim)``.

        Large inputs are evaluated in chunks of :data:`EVALUATION_CHUNK` points,
        which keeps the maps' temporaries in cache (4× faster on the solids).
        """
        uv = np.asarray(uv, dtype=np.float64)
        if len(uv) <= EVALUATION_CHUNK:
            return self._evaluate(uv)
        parts = [self._evaluate(uv[i : i + EVALUATION_CHUNK]) for i in range(0, len(uv), EVALUATION_CHUNK)]
        return np.concatenate([x for x, _ in parts]), np.concatenate([j for _, j in parts])

    def _evaluate(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(self.point(uv), dtype=np.float64)
        if self.jacobian is not None:
            jac = np.asarray(self.jacobian(uv), dtype=np.float64)
        else:
            jac, err = numerical_jacobian(self.point, uv, self.fd_step)
            if err > 1e-6:
                logger.warning("numerical Jacobian of %s has an estimated relative error %.1e", self.name, err)
        d = self.param_dim
        if x.shape != (len(uv), 3) or jac.shape != (len(uv), 3, d):
            raise MeshError(
                f"map {self.name} must return points (N, 3) and Jacobians (N, 3, {d}); "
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
class SurfaceMap(ParametricMap):
    """A vectorized map ``φ: (N, 2) → (N, 3)`` of a surface's parameters with its Jacobian ``(N, 3, 2)``.

    Same parameters as :class:`ParametricMap`.
    """

    param_dim: ClassVar[int] = 2


@dataclass(frozen=True, eq=False)
class SolidMap(ParametricMap):
    """A vectorized map ``φ: (N, 3) → (N, 3)`` of a 3-D parameter domain with its Jacobian ``(N, 3, 3)``.

    Same parameters as :class:`ParametricMap`; the Jacobian must be invertible
    inside every parameter tetrahedron (it may be singular on their faces).
    """

    param_dim: ClassVar[int] = 3


@dataclass(frozen=True, eq=False)
class ParametricPatch:
    """A simplicial parameter domain and its map.

    ``uv`` ``(n, d)`` and ``cells`` ``(m, d + 1)``: triangles for a
    :class:`SurfaceMap` (d = 2), tetrahedra for a :class:`SolidMap` (d = 3);
    ``surface`` is the map (of a surface or a solid).
    """

    uv: np.ndarray
    cells: np.ndarray
    surface: ParametricMap

    def __post_init__(self) -> None:
        uv = np.array(self.uv, dtype=np.float64)
        cells = np.array(self.cells)
        d = self.surface.param_dim
        if uv.ndim != 2 or uv.shape[1] != d:
            raise MeshError(f"parameter points of {self.surface.name} must have shape (n, {d}), got {uv.shape}")
        if cells.size == 0 or len(uv) == 0:
            raise EmptyMeshError(f"patch of {self.surface.name} is empty")
        if cells.ndim != 2 or cells.shape[1] != d + 1 or not np.issubdtype(cells.dtype, np.integer):
            raise MeshError(f"patch cells must be an (m, {d + 1}) integer array, got {cells.shape} {cells.dtype}")
        if not np.isfinite(uv).all():
            raise MeshError(f"patch of {self.surface.name} has non-finite parameter coordinates")
        if cells.min() < 0 or cells.max() >= len(uv):
            raise MeshError(f"patch cell indices must lie in [0, {len(uv) - 1}]")
        p = uv[cells]
        measure = np.abs(np.linalg.det(p[:, 1:] - p[:, :1])) / factorial(d)
        lmax = np.max(np.linalg.norm(p[:, :, None] - p[:, None, :], axis=-1), axis=(1, 2))
        bad = np.flatnonzero(~(factorial(d) * measure > 1e-10 * lmax**d))
        if len(bad):
            raise DegenerateMeshError(
                f"{len(bad)} parameter simplices of {self.surface.name} have zero measure (first: {bad[0]})",
                cells=bad,
            )
        cells = cells.astype(np.intp)
        uv.setflags(write=False)
        cells.setflags(write=False)
        object.__setattr__(self, "uv", uv)
        object.__setattr__(self, "cells", cells)

    @property
    def n_cells(self) -> int:
        """Number of parameter simplices."""
        return len(self.cells)
