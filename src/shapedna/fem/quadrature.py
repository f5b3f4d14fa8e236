"""Quadrature rules on the reference simplex, selected by exact polynomial degree.

The rules are collapsed-coordinate (Stroud conical product) rules: Gauss–Jacobi
in the collapsed directions, Gauss–Legendre in the last one.  They exist for
every degree and dimension, have positive weights and all points inside the
simplex; a rule of degree ``q`` integrates every polynomial of total degree
``≤ q`` exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["QuadratureRule", "simplex_quadrature"]


@dataclass(frozen=True)
class QuadratureRule:
    """Points and weights on the reference simplex.

    Attributes
    ----------
    points : (q, d) array
        Points in the reference simplex ``{x ≥ 0, Σx ≤ 1}``.
    weights : (q,) array
        Weights; they sum to the simplex volume ``1/d!``.
    degree : int
        Exact polynomial degree.
    """

    points: np.ndarray
    weights: np.ndarray
    degree: int

    @property
    def n_points(self) -> int:
        """Number of points."""
        return len(self.weights)


def _gauss_jacobi01(n: int, alpha: int) -> tuple[np.ndarray, np.ndarray]:
    """n-point Gauss rule on [0, 1] for the weight (1 − t)^alpha, by Golub–Welsch.

    The nodes are the eigenvalues of the Jacobi matrix of the monic Jacobi
    polynomials P_k^(alpha, 0) (mapped from [−1, 1]); the weights are the
    total mass times the squared first components of the eigenvectors.
    """
    a, b = float(alpha), 0.0
    k = np.arange(n, dtype=np.float64)
    s = 2 * k + a + b
    with np.errstate(divide="ignore", invalid="ignore"):
        diag = np.where(s == 0, (b - a) / (a + b + 2), (b * b - a * a) / (s * (s + 2)))
    diag[0] = (b - a) / (a + b + 2)
    m = k[1:]
    sm = 2 * m + a + b
    off = np.sqrt(4 * m * (m + a) * (m + b) * (m + a + b) / (sm**2 * (sm + 1) * (sm - 1)))
    x, vec = np.linalg.eigh(np.diag(diag) + np.diag(off, 1) + np.diag(off, -1))
    mass = 2.0 ** (a + b + 1) / (a + b + 1)  # ∫_{-1}^{1} (1 − x)^a dx for integer a, b = 0
    w = mass * vec[0] ** 2
    return (1.0 + x) / 2.0, w / 2.0 ** (alpha + 1)


@lru_cache(maxsize=64)
def simplex_quadrature(dim: int, degree: int) -> QuadratureRule:
    """Quadrature rule exact to ``degree`` on the reference simplex of dimension ``dim``.

    Parameters
    ----------
    dim : int
        1 (interval), 2 (triangle) or 3 (tetrahedron).
    degree : int
        Polynomial degree to integrate exactly (≥ 0).

    Returns
    -------
    QuadratureRule
        With ``ceil((degree + 1) / 2) ** dim`` points.
    """
    if dim not in (1, 2, 3):
        raise ValueError(f"simplex quadrature is available for dim 1, 2, 3, not {dim}")
    if degree < 0:
        raise ValueError(f"quadrature degree must be >= 0, got {degree}")
    n = max(1, (degree + 2) // 2)
    rules = [_gauss_jacobi01(n, dim - 1 - i) for i in range(dim)]
    grids = np.meshgrid(*[r[0] for r in rules], indexing="ij")
    wgrid = np.meshgrid(*[r[1] for r in rules], indexing="ij")
    t = np.stack([g.ravel() for g in grids], axis=1)
    w = np.prod(np.stack([g.ravel() for g in wgrid], axis=1), axis=1)
    # collapse the cube onto the simplex: x_i = t_i * prod_{j<i} (1 - t_j)
    x = np.empty_like(t)
    scale = np.ones(len(t))
    for i in range(dim):
        x[:, i] = t[:, i] * scale
        scale = scale * (1.0 - t[:, i])
    pts, wts = np.ascontiguousarray(x), w
    pts.setflags(write=False)
    wts.setflags(write=False)
    return QuadratureRule(pts, wts, degree)
