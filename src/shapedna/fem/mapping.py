"""The geometry seam: maps from the reference cell to the true cell.

Assembly needs from a shape only, at quadrature points of every cell, the
image point ``x`` and the Jacobian ``J = ∂x/∂ξ`` of the map from the reference
simplex.  Any object with the :class:`CellMap` interface can be assembled:
flat triangles and tetrahedra (:class:`AffineSimplexMap`), parametrized
surfaces, NURBS patches and curved (isoparametric) cells.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["AffineSimplexMap", "CellMap"]


@runtime_checkable
class CellMap(Protocol):
    """Map from the reference ``ref_dim``-simplex to each of ``n_cells`` cells in R^``space_dim``."""

    ref_dim: int
    space_dim: int
    n_cells: int
    #: True when J is constant on each cell (then assembly can use exact
    #: reference integrals and needs no quadrature for the geometry).
    is_affine: bool

    def evaluate(self, ref_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points and Jacobians at reference points ``(q, ref_dim)``.

        Returns
        -------
        x : (n_cells, q, space_dim) array
        jac : (n_cells, q, space_dim, ref_dim) array
        """
        ...


class AffineSimplexMap:
    """The affine map of each straight simplex: ``x(ξ) = v0 + Σ ξ_i (v_i − v0)``.

    Parameters
    ----------
    points : (n, space_dim) array
    cells : (m, ref_dim + 1) int array
        Vertex order defines the map; pass the DOF map's sorted cells.
    """

    is_affine = True

    def __init__(self, points: np.ndarray, cells: np.ndarray) -> None:
        v = np.asarray(points, dtype=np.float64)[np.asarray(cells)]
        self.origin = v[:, 0]  # (m, s)
        self.jacobian = np.ascontiguousarray((v[:, 1:] - v[:, :1]).transpose(0, 2, 1))  # (m, s, d)
        self.n_cells, self.space_dim, self.ref_dim = self.jacobian.shape

    def evaluate(self, ref_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points and (constant) Jacobians at ``ref_points``; see :class:`CellMap`."""
        ref = np.asarray(ref_points, dtype=np.float64)
        x = self.origin[:, None, :] + np.einsum("msd,qd->mqs", self.jacobian, ref)
        jac = np.broadcast_to(self.jacobian[:, None], (self.n_cells, len(ref), self.space_dim, self.ref_dim))
        return x, jac


class ParametricCellMap:
    """Cells of parametrized patches: ``ξ ↦ φ(uv₀ + Jₚ ξ)`` with ``J = ∂φ/∂(u,v) · Jₚ``.

    Parameters
    ----------
    patches : sequence of (uv, cells, surface_map)
        Parameter points ``(n, 2)``, parameter triangles ``(m, 3)`` (vertex
        order defines the map) and an object with ``evaluate(uv) -> (x, J)``.
        Cells of all patches are numbered consecutively.
    """

    is_affine = False
    ref_dim = 2
    space_dim = 3

    def __init__(self, patches) -> None:
        self._patches = []
        for uv, cells, surface in patches:
            v = np.asarray(uv, dtype=np.float64)[np.asarray(cells)]  # (m, 3, 2)
            origin = v[:, 0]
            jp = (v[:, 1:] - v[:, :1]).transpose(0, 2, 1)  # (m, 2, 2): columns uv1 - uv0, uv2 - uv0
            self._patches.append((origin, jp, surface))
        self.n_cells = sum(len(o) for o, _, _ in self._patches)

    def parameter_points(self, ref_points: np.ndarray) -> list[np.ndarray]:
        """Parameter coordinates ``(m, q, 2)`` of the reference points, per patch."""
        ref = np.asarray(ref_points, dtype=np.float64)
        return [o[:, None, :] + np.einsum("mab,qb->mqa", jp, ref) for o, jp, _ in self._patches]

    def evaluate(self, ref_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points and Jacobians at ``ref_points``; see :class:`CellMap`."""
        xs, js = [], []
        for uvq, (_, jp, surface) in zip(self.parameter_points(ref_points), self._patches, strict=True):
            m, q, _ = uvq.shape
            x, jphi = surface.evaluate(uvq.reshape(-1, 2))
            xs.append(x.reshape(m, q, 3))
            js.append(np.einsum("mqsa,mab->mqsb", jphi.reshape(m, q, 3, 2), jp))
        return np.concatenate(xs), np.concatenate(js)
