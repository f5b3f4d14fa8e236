"""Parametrized surfaces and solids: a simplicial parameter domain and a map into R³.

The finite elements live on the parameter triangles and every integral is
evaluated on the true surface through the map and its first fundamental
form, so the geometry carries no discretization error.  Solids work the
same way with tetrahedra in a 3-D parameter domain and a map with a 3×3
Jacobian (:class:`SolidMap`, :class:`ParametricSolid`).  A surface may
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
from math import factorial
from typing import ClassVar

import numpy as np

from ..errors import DegenerateMeshError, EmptyMeshError, MeshError

__all__ = ["ParametricPatch", "ParametricSolid", "ParametricSurface", "SolidMap", "SurfaceMap", "numerical_jacobian"]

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
class SurfaceMap:
    """A vectorized map ``φ: (N, 2) → (N, 3)`` with its Jacobian ``(N, 2) → (N, 3, 2)``.

    :class:`SolidMap` is the same for a 3-D parameter domain (Jacobian 3×3).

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
    param_dim: ClassVar[int] = 2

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
class SolidMap(SurfaceMap):
    """A vectorized map ``φ: (N, 3) → (N, 3)`` of a 3-D parameter domain with its Jacobian ``(N, 3, 3)``.

    Same parameters as :class:`SurfaceMap`; the Jacobian must be invertible
    inside every parameter tetrahedron (it may be singular on their faces).
    """

    param_dim: ClassVar[int] = 3


@dataclass(frozen=True, eq=False)
class ParametricPatch:
    """A simplicial parameter domain and its map.

    ``uv`` ``(n, d)`` and ``cells`` ``(m, d + 1)``: triangles for a
    :class:`SurfaceMap` (d = 2), tetrahedra for a :class:`SolidMap` (d = 3);
    ``surface`` is the map.
    """

    uv: np.ndarray
    cells: np.ndarray
    surface: SurfaceMap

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


def _patches_hash(patches: Sequence[ParametricPatch]) -> str:
    h = hashlib.sha256()
    for p in patches:
        h.update(p.surface.name.encode())
        h.update(np.ascontiguousarray(p.uv).tobytes())
        h.update(np.ascontiguousarray(p.cells, dtype=np.int64).tobytes())
    return h.hexdigest()


def _moved_patches(patches: Sequence[ParametricPatch], m: np.ndarray, t: np.ndarray) -> tuple[ParametricPatch, ...]:
    """The patches with every map followed by ``x ↦ M x + t``."""

    def wrap(s: SurfaceMap) -> SurfaceMap:
        jac = None
        if s.jacobian is not None:
            sj = s.jacobian

            def jac(uv: np.ndarray, sj=sj) -> np.ndarray:
                return np.einsum("ij,njk->nik", m, sj(uv))

        return type(s)(lambda uv, sp=s.point: sp(uv) @ m.T + t, jac, name=f"{s.name}∘affine", fd_step=s.fd_step)

    return tuple(ParametricPatch(p.uv, p.cells, wrap(p.surface)) for p in patches)


def _similarity_factor(m: np.ndarray) -> float | None:
    """``s`` if ``M`` is ``s`` times an orthogonal matrix, else None."""
    s = abs(np.linalg.det(m)) ** (1 / 3)
    return s if np.allclose(m.T @ m, s * s * np.eye(3), rtol=1e-12, atol=1e-12 * s * s) else None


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
        wrong = [p.surface.name for p in patches if p.surface.param_dim != 2]
        if wrong:
            raise MeshError(f"{wrong[0]} has 3-D parameters: a solid, use ParametricSolid")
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
        return _patches_hash(self.patches)

    def transformed(self, matrix: np.ndarray | None = None, offset: Sequence[float] | None = None) -> ParametricSurface:
        """The surface moved by ``x ↦ M x + t`` (same parametrization)."""
        m = np.eye(3) if matrix is None else np.asarray(matrix, dtype=np.float64)
        t = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        s = _similarity_factor(m)
        area = self.exact_area * s * s if self.exact_area is not None and s is not None else None
        return ParametricSurface(
            _moved_patches(self.patches, m, t), source=self.source, exact_area=area, notes=self.notes
        )


@dataclass(frozen=True, eq=False)
class ParametricSolid:
    """A solid given by tetrahedrized 3-D parameter domains and maps with 3×3 Jacobians.

    Patches are glued where they map to the same points, as for surfaces;
    boundary faces are the faces that no other tetrahedron shares after
    gluing.

    Attributes
    ----------
    patches : tuple of ParametricPatch
        Each with a :class:`SolidMap`.
    source : str
    exact_volume : float or None
    notes : tuple of str
    """

    patches: tuple[ParametricPatch, ...]
    source: str = ""
    exact_volume: float | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        patches = tuple(self.patches)
        if not patches:
            raise EmptyMeshError("a parametric solid needs at least one patch")
        wrong = [p.surface.name for p in patches if p.surface.param_dim != 3]
        if wrong:
            raise MeshError(f"patches of a parametric solid need SolidMaps (3-D parameters); {wrong[0]} is not one")
        object.__setattr__(self, "patches", patches)

    @property
    def n_cells(self) -> int:
        """Total number of parameter tetrahedra."""
        return sum(p.n_cells for p in self.patches)

    def vertex_points(self) -> list[np.ndarray]:
        """Images of the parameter vertices, per patch."""
        return [p.surface.evaluate(p.uv)[0] for p in self.patches]

    def content_hash(self) -> str:
        """SHA-256 of the parameter tetrahedrizations and the map names."""
        return _patches_hash(self.patches)

    def transformed(self, matrix: np.ndarray | None = None, offset: Sequence[float] | None = None) -> ParametricSolid:
        """The solid moved by ``x ↦ M x + t`` (same parametrization)."""
        m = np.eye(3) if matrix is None else np.asarray(matrix, dtype=np.float64)
        t = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        s = _similarity_factor(m)
        vol = self.exact_volume * s**3 if self.exact_volume is not None and s is not None else None
        return ParametricSolid(
            _moved_patches(self.patches, m, t), source=self.source, exact_volume=vol, notes=self.notes
        )
