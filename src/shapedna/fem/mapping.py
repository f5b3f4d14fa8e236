"""The geometry seam: maps from the reference cell to the true cell.

Assembly needs from a shape only, at quadrature points of every cell, the
image point ``x`` and the Jacobian ``J = ∂x/∂ξ`` of the map from the reference
simplex.  Any object with the :class:`CellMap` interface can be assembled:
flat triangles and tetrahedra (:class:`AffineSimplexMap`), curved
(isoparametric) cells (:class:`NodalCellMap`), and the cell maps that shapes
bring themselves (parametrized surfaces, NURBS patches and mapped solids:
:class:`shapedna.geometry.parametric.ParametricCellMap`).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["AffineSimplexMap", "CellMap", "NodalCellMap"]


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
