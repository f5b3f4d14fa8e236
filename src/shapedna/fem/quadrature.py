"""Quadrature rules on the reference simplex, selected by exact polynomial degree.

The general rules are collapsed-coordinate (Stroud conical product) rules:
Gauss–Jacobi in the collapsed directions, Gauss–Legendre in the last one.  They
exist for every degree and dimension, have positive weights and all points
inside the simplex; a rule of degree ``q`` integrates every polynomial of total
degree ``≤ q`` exactly.  On tetrahedra, where the collapsed rules need
``ceil((q + 1) / 2)³`` points, fully symmetric rules with positive weights and
interior points replace them where they are known here (:data:`TET_SYMMETRIC`):
14 points for degrees 4–5 (27 collapsed), 24 for degree 6 (64), 35 for degree 7
(64), 46 for degree 8 (125), 66 for degree 9 (125) and 94 for degree 10 (216).
Their orbit parameters were found by solving the S4-invariant moment equations
(Levenberg–Marquardt from random starts with the points mapped into the
tetrahedron and the weights kept positive, then Newton; residual ~1e-14) and are
checked against every monomial in the tests.  Degrees 4–8 have the point counts
of the literature's rules (Keast's, Walkington's, Xiao–Gimbutas'); for degrees 9
and 10 smaller rules are known (about 59–61 and 81 points) but were not found here.
Curved tetrahedra integrate with degree ``2p + 2``: P3 takes the 46-point rule,
P4 the 94-point one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["QuadratureRule", "default_quadrature_degree", "simplex_quadrature"]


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


#: Fully symmetric tetrahedron rules by exact degree: orbits in barycentric coordinates
#: ``(kind, parameters, weight)`` with ``S4 = (¼, ¼, ¼, ¼)``, ``S31 = (a, a, a, 1 − 3a)``,
#: ``S22 = (a, a, ½ − a, ½ − a)``, ``S211 = (a, a, b, 1 − 2a − b)``, ``S1111 = (a, b, c, 1 − a − b − c)``
#: and all their distinct permutations; the weight is each point's, and all weights sum to 1/6.
TET_SYMMETRIC: dict[int, tuple[tuple[str, tuple[float, ...], float], ...]] = {
    5: (
        ("S31", (0.09273525031089104,), 0.012248840519393584),
        ("S31", (0.3108859192632998,), 0.01878132095300222),
        ("S22", (0.045503704125651946,), 0.007091003462847248),
    ),
    6: (
        ("S31", (0.21460287125910904,), 0.0066537917096999456),
        ("S31", (0.040673958534617444,), 0.0016795351758871096),
        ("S31", (0.32233789014228437,), 0.009226196923939363),
        ("S211", (0.06366100187501397, 0.6030056647916521), 0.008035714285713412),
    ),
    7: (
        ("S4", (), 0.015914214910688347),
        ("S31", (0.3157011497782027,), 0.007054930201661195),
        ("S22", (0.05048982259839615,), 0.005316154638809601),
        ("S211", (0.18883383102600093, 0.04716070036099762), 0.006201188454722434),
        ("S211", (0.021265472541483154, 0.8108302410985492), 0.0013517951383172219),
    ),
    8: (
        ("S31", (0.1838300994974898,), 0.009823054650795946),
        ("S31", (0.08596143950892203,), 0.0035209243208993123),
        ("S31", (0.3152083964845488,), 0.005888763535475193),
        ("S31", (0.026748455835804853,), 0.0004812037393678397),
        ("S22", (0.06049049590266467,), 0.005660334548079859),
        ("S211", (0.02307042381830891, 0.22698302944138354), 0.001242740270373046),
        ("S211", (0.2063546504207182, 0.569460217150989), 0.003244665928963143),
    ),
    9: (
        ("S31", (0.2802709387132365,), 0.0036067443725759686),
        ("S31", (0.04284029883826011,), 0.0012882962123329485),
        ("S31", (0.32752263723289843,), 0.0032154184559866953),
        ("S22", (0.11685517795318001,), 0.005269730373930397),
        ("S211", (0.45413684798530174, 0.007569218225327105), 0.0016661293310435788),
        ("S211", (0.030284756359693257, 0.22373135091660298), 0.0014535742106858052),
        ("S211", (0.20434370800499893, 0.06616410338491892), 0.0033410134122155615),
        ("S211", (0.16034843354244627, 0.6484926793476419), 0.0020898204010135497),
    ),
    10: (
        ("S31", (0.2720197058290935,), 0.0022014686390806042),
        ("S31", (0.10248605353832373,), 0.0015549354471204697),
        ("S31", (0.3140644890292485,), 0.002316576202376293),
        ("S31", (0.017757425331082013,), 0.00016078178784501132),
        ("S22", (0.1596877842987132,), 0.0011447410200551066),
        ("S211", (0.1736554868905159, 0.6332805483174195), 0.001982888773247511),
        ("S211", (0.41340160537657705, 0.010751582513395891), 0.0014915961344167544),
        ("S211", (0.37128706605746864, 0.2072462114233532), 0.0012552814838928134),
        ("S211", (0.11640382870278417, 0.2676801673406758), 0.003810919011999181),
        ("S211", (0.03318644052308377, 0.3416360972050482), 0.0017010629519722132),
        ("S211", (0.02961219452331565, 0.8065936990919249), 0.0009968493311920711),
    ),
}


def _orbit(kind: str, params: tuple[float, ...]) -> np.ndarray:
    """The distinct permutations of one orbit's barycentric point, ``(n, 4)``."""
    import itertools

    if kind == "S4":
        base = (0.25, 0.25, 0.25, 0.25)
    elif kind == "S31":
        (a,) = params
        base = (a, a, a, 1 - 3 * a)
    elif kind == "S22":
        (a,) = params
        base = (a, a, 0.5 - a, 0.5 - a)
    elif kind == "S211":
        a, b = params
        base = (a, a, b, 1 - 2 * a - b)
    else:  # S1111
        a, b, c = params
        base = (a, b, c, 1 - a - b - c)
    return np.array(sorted(set(itertools.permutations(base))))


def _tet_symmetric(degree: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Points (in ``x = (λ₂, λ₃, λ₄)``) and weights of the smallest symmetric rule of at least ``degree``."""
    fits = [d for d in TET_SYMMETRIC if d >= degree]
    if not fits:
        return None
    orbits = TET_SYMMETRIC[min(fits)]
    bary = [_orbit(kind, params) for kind, params, _ in orbits]
    weights = np.concatenate([np.full(len(b), w) for b, (_, _, w) in zip(bary, orbits, strict=True)])
    return np.concatenate(bary)[:, 1:], weights


def default_quadrature_degree(degree: int, dim: int) -> int:
    """Quadrature exactness on curved cells for Lagrange degree p: 2p + 4 on triangles, 2p + 2 on tetrahedra.

    The integrands are polynomials of degree 2p times the metric's smooth factors; the margin keeps
    the quadrature error below the discretization error at every degree (``tests/fem``).  Flat
    cells are integrated exactly with degree 2p.
    """
    return 2 * degree + (4 if dim == 2 else 2)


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
        With ``ceil((degree + 1) / 2) ** dim`` points, or a symmetric tetrahedron rule with fewer.
    """
    if dim not in (1, 2, 3):
        raise ValueError(f"simplex quadrature is available for dim 1, 2, 3, not {dim}")
    if degree < 0:
        raise ValueError(f"quadrature degree must be >= 0, got {degree}")
    n = max(1, (degree + 2) // 2)
    symmetric = _tet_symmetric(degree) if dim == 3 and degree >= 4 else None
    if symmetric is not None and len(symmetric[1]) < n**3:
        pts, wts = np.ascontiguousarray(symmetric[0]), symmetric[1]
        pts.setflags(write=False)
        wts.setflags(write=False)
        return QuadratureRule(pts, wts, degree)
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
