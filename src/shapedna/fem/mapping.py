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

__all__ = ["AffineSimplexMap", "CellMap", "NodalCellMap", "ParametricCellMap"]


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
    """Cells of parametrized patches: ``ξ ↦ φ(uv₀ + Jₚ ξ)`` with ``J = ∂φ/∂u · Jₚ``.

    Works for surfaces (parameter triangles, ``J`` 3×2) and solids
    (parameter tetrahedra, ``J`` 3×3) alike: ``ref_dim`` is the dimension of
    the parameter domain.

    Parameters
    ----------
    patches : sequence of (uv, cells, map)
        Parameter points ``(n, d)``, parameter simplices ``(m, d + 1)`` (vertex
        order defines the map) and an object with ``evaluate(uv) -> (x, J)``.
        Cells of all patches are numbered consecutively; all patches must
        have the same ``d``.
    """

    is_affine = False
    space_dim = 3

    def __init__(self, patches) -> None:
        self._patches = []
        dims = set()
        for uv, cells, surface in patches:
            v = np.asarray(uv, dtype=np.float64)[np.asarray(cells)]  # (m, d + 1, d)
            origin = v[:, 0]
            jp = (v[:, 1:] - v[:, :1]).transpose(0, 2, 1)  # (m, d, d): columns uv_i - uv_0
            self._patches.append((origin, jp, surface))
            dims.add(v.shape[2])
        if len(dims) != 1:
            raise ValueError(f"all patches of a cell map need the same parameter dimension, got {sorted(dims)}")
        self.ref_dim = dims.pop()
        self.n_cells = sum(len(o) for o, _, _ in self._patches)

    def parameter_points(self, ref_points: np.ndarray) -> list[np.ndarray]:
        """Parameter coordinates ``(m, q, d)`` of the reference points, per patch."""
        ref = np.asarray(ref_points, dtype=np.float64)
        return [o[:, None, :] + np.einsum("mab,qb->mqa", jp, ref) for o, jp, _ in self._patches]

    def evaluate(self, ref_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points and Jacobians at ``ref_points``; see :class:`CellMap`."""
        xs, js = [], []
        d = self.ref_dim
        for uvq, (_, jp, surface) in zip(self.parameter_points(ref_points), self._patches, strict=True):
            m, q, _ = uvq.shape
            x, jphi = surface.evaluate(uvq.reshape(-1, d))
            xs.append(x.reshape(m, q, 3))
            js.append(np.einsum("mqsa,mab->mqsb", jphi.reshape(m, q, 3, d), jp))
        return np.concatenate(xs), np.concatenate(js)


class NodalCellMap:
    """Curved (isoparametric) cells: ``x(ξ) = Σᵢ Nᵢ(ξ) Xᵢ`` with the element's own basis ``Nᵢ``.

    Parameters
    ----------
    node_points : (m, n_basis, space_dim) array
        Position of every local node of every cell (in the element's node order).
    element : LagrangeElement
        The geometry element (degree p: degree-p geometry).
    """

    is_affine = False

    def __init__(self, node_points: np.ndarray, element) -> None:
        self.node_points = np.asarray(node_points, dtype=np.float64)
        self.element = element
        self.n_cells, nb, self.space_dim = self.node_points.shape
        if nb != element.n_basis:
            raise ValueError(f"{nb} nodes per cell for an element with {element.n_basis} basis functions")
        self.ref_dim = element.dim

    def evaluate(self, ref_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points and Jacobians at ``ref_points``; see :class:`CellMap`."""
        phi, dphi = self.element.tabulate(ref_points)
        x = np.einsum("qi,mis->mqs", phi, self.node_points, optimize=True)
        jac = np.einsum("qid,mis->mqsd", dphi, self.node_points, optimize=True)
        return x, jac
