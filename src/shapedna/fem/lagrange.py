"""Lagrange elements of any degree on reference simplices, from one definition.

An element is its node set plus the inverse of the Vandermonde matrix of the
monomials at those nodes.  Nodes are ordered by entity: vertices, then the
interior nodes of each edge, then of each face (tetrahedra), then of the cell.
Entity-interior nodes run in lexicographic order of their lattice
multi-index relative to the entity's vertices *in ascending local order*;
with cell vertices sorted by global number (see :mod:`shapedna.fem.dofmap`)
two cells sharing an entity therefore agree on the order of its nodes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations
from math import comb

import numpy as np

__all__ = ["LagrangeElement", "lagrange_element", "lattice_interior", "reference_vertices"]

MAX_DEGREE = 8


def reference_vertices(dim: int) -> np.ndarray:
    """Vertices of the reference simplex: the origin and the unit vectors, ``(dim + 1, dim)``."""
    return np.vstack([np.zeros(dim), np.eye(dim)])


def lattice_interior(n_vertices: int, degree: int) -> np.ndarray:
    """Multi-indices with ``n_vertices`` positive entries summing to ``degree``, lexicographic.

    Returns an ``(c, n_vertices)`` int array; ``c = C(degree - 1, n_vertices - 1)``.
    """

    def rec(n: int, total: int) -> list[list[int]]:
        if n == 1:
            return [[total]] if total >= 1 else []
        return [[i, *rest] for i in range(total - n + 1, 0, -1) for rest in rec(n - 1, total - i)]

    out = np.array(rec(n_vertices, degree), dtype=np.intp).reshape(-1, n_vertices)
    return out


def _monomial_exponents(dim: int, degree: int) -> np.ndarray:
    exps = [e for e in np.ndindex(*([degree + 1] * dim)) if sum(e) <= degree]
    return np.array(sorted(exps, key=lambda e: (sum(e), e)), dtype=np.intp)


@dataclass(frozen=True, eq=False)
class LagrangeElement:
    """Nodal Lagrange element of degree ``degree`` on the reference ``dim``-simplex.

    Attributes
    ----------
    dim : int
        Reference dimension (2 triangle, 3 tetrahedron).
    degree : int
        Polynomial degree p.
    nodes : (n_basis, dim) array
        Nodal points, entity-ordered.
    entity_dofs : tuple of tuple of tuple of int
        ``entity_dofs[e][j]`` lists the local basis functions interior to the
        ``j``-th entity of dimension ``e`` (entities of dimension ``e`` are the
        ``(e+1)``-subsets of the cell's vertices in lexicographic order).
    """

    dim: int
    degree: int
    nodes: np.ndarray
    entity_dofs: tuple[tuple[tuple[int, ...], ...], ...]
    _exponents: np.ndarray
    _coefficients: np.ndarray

    @property
    def n_basis(self) -> int:
        """Number of basis functions, ``C(p + dim, dim)``."""
        return len(self.nodes)

    def _monomials(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Monomials and their gradients at points ``x`` (q, dim)."""
        e = self._exponents  # (nm, dim)
        powers = x[:, None, :] ** e[None, :, :]  # (q, nm, dim)
        vals = np.prod(powers, axis=2)
        grads = np.empty((*vals.shape, self.dim))
        for a in range(self.dim):
            ea = e[:, a]
            dpow = np.where(ea > 0, ea * x[:, None, a] ** np.maximum(ea - 1, 0), 0.0)
            others = np.prod(np.delete(powers, a, axis=2), axis=2)
            grads[:, :, a] = dpow * others
        return vals, grads

    def tabulate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Basis values and reference gradients.

        Parameters
        ----------
        points : (q, dim) array
            Points in reference coordinates.

        Returns
        -------
        values : (q, n_basis) array
        gradients : (q, n_basis, dim) array
        """
        x = np.atleast_2d(np.asarray(points, dtype=np.float64))
        vals, grads = self._monomials(x)
        c = self._coefficients
        return vals @ c, np.einsum("qmd,mi->qid", grads, c)


@lru_cache(maxsize=32)
def lagrange_element(dim: int, degree: int) -> LagrangeElement:
    """The Lagrange element of ``degree`` on the reference ``dim``-simplex.

    Parameters
    ----------
    dim : int
        2 or 3.
    degree : int
        1 ≤ degree ≤ 8 (equispaced nodes; beyond that the Vandermonde matrix
        becomes too ill-conditioned to be useful).
    """
    if dim not in (2, 3):
        raise ValueError(f"Lagrange elements exist here for dim 2 and 3, not {dim}")
    if not 1 <= degree <= MAX_DEGREE:
        raise ValueError(f"element degree must be between 1 and {MAX_DEGREE}, got {degree}")
    verts = reference_vertices(dim)
    nodes: list[np.ndarray] = []
    entity_dofs: list[tuple[tuple[int, ...], ...]] = []
    for edim in range(dim + 1):
        per_entity = []
        for ent in combinations(range(dim + 1), edim + 1):
            mi = lattice_interior(edim + 1, degree)
            pts = (mi / degree) @ verts[list(ent)]
            start = sum(len(n) for n in nodes)
            nodes.append(pts.reshape(-1, dim))
            per_entity.append(tuple(range(start, start + len(mi))))
        entity_dofs.append(tuple(per_entity))
    node_arr = np.vstack(nodes)
    exps = _monomial_exponents(dim, degree)
    assert len(node_arr) == comb(degree + dim, dim) == len(exps)
    vander = np.prod(node_arr[:, None, :] ** exps[None, :, :], axis=2)
    coeffs = np.linalg.solve(vander, np.eye(len(node_arr)))
    node_arr.setflags(write=False)
    coeffs.setflags(write=False)
    return LagrangeElement(dim, degree, node_arr, tuple(entity_dofs), exps, coeffs)
