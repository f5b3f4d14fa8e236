"""Geometry read off the spectrum: area, boundary length and Euler characteristic from the heat trace.

For a surface, the heat trace ``Z(t) = Σ e^(−λ_i t)`` has the small-t expansion

    Z(t) = A/(4πt) ∓ L/(8√(πt)) + c₀ + c₁√t + c₂t + …     (− Dirichlet, + Neumann)

with only integer powers ``c₀ + c₂t + c₄t² + …`` on a closed surface.  The
constant term is ``c₀ = χ/6`` for closed smooth surfaces and smooth
boundaries; for a polygon it is the corner term ``Σ (π² − α²)/(24πα)``; for a
polyhedral mesh it is ``Σ_v (4π² − α_v²)/(24πα_v)`` over the cone angles α_v
(:func:`shapedna.geometry.mesh.subdivision.cone_constant_term`), which tends to
``χ/6`` as a mesh of a smooth surface is refined (a cube: 7/18, not 1/3).

Only the lowest k eigenvalues are known; the spectrum is cut in its last gap
and the cut is modelled exactly, every term with its own Weyl remainder.

Finite-element eigenvalues of degree p err by a relative ``≈ C λ^p`` (smooth
eigenfunctions, exact geometry), which changes the heat trace by
``−C t Σ λ_i^(p+1) e^(−λ_i t)``; for a spectrum known to come from degree-p
elements this column is fitted too (its coefficient absorbs C), so the
slightly-too-high upper eigenvalues do not bias the fit, and the error model
itself counts as uncertain by half the error it fitted (on the P3 sphere,
whose error is known exactly, the model misses the error's effect on the heat
trace by 8–31 % over the windows).  Finite-element spectra get the relative
tolerances 1e-9 … 1e-4 instead of 1e-13 … 1e-9.

Both are fitted by :mod:`shapedna.fingerprint.heat_trace_fit`: the spectrum is cut in its last
gap and the cut modelled exactly (every term with its incomplete-gamma Weyl
remainder); the least squares are weighted by what is left, the counting
function's fluctuation beyond the cut ``e^(−Λt)·F`` plus a relative tolerance
``δ·Z`` (1e-13 … 1e-9, each a fit of its own); windows ``[a, r·a]/Λ`` (``a``
8–30, ``r`` 1.5–6) with 1–5 correction terms are accepted by their weighted
residual, and not where a periodic orbit read off the spectrum's own length
spectrum (``e^(−ℓ²/4t)``, the bouncing ball of a narrow annulus) exceeds δ.
Each invariant comes from the accepted fit with the smallest bound — the
fluctuation and the tolerance carried through the least squares as a worst
case, plus twice the change when one more term is fitted — widened to cover
every accepted fit whose bound is within three times the best.  χ is
"confident" when the whole interval ``6c₀ ± uncertainty`` rounds to the same
integer.  The bounds hold once the spectrum reaches its asymptotic regime
(``8/λ_k`` well below the squared width of a narrow domain and its squared
radii of curvature); with fewer eigenvalues they can be too small — measured
with 500: the annuli 0.3 and 0.5 Dirichlet give 6c₀ − χ = 1.1e-2 ± 6.4e-3 and
3.0e-3 ± 1.8e-3 (χ still confident), with 200 the hemisphere Dirichlet area
2.2e-5 ± 2.3e-6.

Measured (see ``tests/fingerprint/test_invariants.py``): from 1000 exact
eigenvalues of the disk, annuli with radius ratios 0.3, 0.5, 0.7, the
hemisphere (Dirichlet and Neumann), the sphere, the flat torus and rectangles:
every error within its bound, χ confident on every smooth one (6c₀ within
5.3e-3 of χ, bounds up to 0.068 for the annulus 0.7 Neumann); area within
2.7e-6 (annulus 0.5 Neumann; 5e-8 for the disks and hemispheres) and boundary
length within 5.0e-5 (annulus 0.5 Neumann; 2e-6 for the disks and
hemispheres); the Neumann cases are the harder ones (their √t coefficient is
five times the Dirichlet one, ``5∫κ²/(256√π)`` against ``∫κ²/(256√π)``, and the
annuli's bouncing ball limits the windows).
From shapedna's own P3 spectra (exact geometry, 20–30 DOFs per eigenvalue),
every error within its bound and χ confident: sphere k 200 / 500, 6c₀ =
2.0012 ± 0.0027 / 2.0004 ± 0.0013; torus R=2 r=1 k 300 / 500, 0.059 ± 0.14 /
0.049 ± 0.091; disk (Dirichlet) k 300, 0.978 ± 0.075 with area and length
within 1.5e-4 and 1.4e-3; the smooth genus-2 ``double-torus`` k 500,
−1.88 ± 0.23 (11,050 DOFs) and −1.86 ± 0.33 (16,018).  The number of
eigenvalues needed grows with area × curvature²: the window must reach
t ≪ (radius of curvature)² with ``t ≥ 8/λ_k``.  Too few DOFs per eigenvalue
(P2 with 3 per eigenvalue: 6c₀ = 0.77 ± 15) make the upper eigenvalues so wrong
that no fit recovers χ; the uncertainty then says so.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..geometry import Shape
from ..solve import Spectrum
from ..solve.spectrum import problem_kind
from .heat_trace_fit import exact_estimates

logger = logging.getLogger(__name__)

__all__ = [
    "Estimate",
    "SolidInvariants",
    "SurfaceInvariants",
    "discrete_constant_term",
    "heat_trace_invariants",
    "solid_heat_trace_invariants",
    "weyl_area",
]

WINDOWS = (12.0, 15.0, 18.0)  # solids: windows [a, 10a] / λ_k ...
SOLID_EXTRA_TERMS = (1, 2, 3)  # ... with these numbers of terms


@dataclass(frozen=True)
class Estimate:
    """A value with an uncertainty (the spread of the fits)."""

    value: float
    uncertainty: float

    def to_dict(self) -> dict[str, float]:
        """``{"value": .., "uncertainty": ..}``."""
        return {"value": self.value, "uncertainty": self.uncertainty}


@dataclass(frozen=True)
class SurfaceInvariants:
    """Invariants of a surface estimated from its spectrum.

    Attributes
    ----------
    area : Estimate
    boundary_length : Estimate or None
        None for closed surfaces.
    constant_term : Estimate
        c₀ of the heat trace: χ/6 for smooth closed surfaces and smooth
        boundaries, the corner term ``Σ (π² − α²)/(24πα)`` for a polygon, the
        cone sum for a coarse polyhedron (see the module docstring).
    euler_characteristic : Estimate
        ``6 c₀`` — the Euler characteristic when c₀ = χ/6.
    chi : int
        ``6 c₀`` rounded.
    chi_confident : bool
        Whether the rounding is unambiguous: the whole interval
        ``6 c₀ ± uncertainty`` rounds to ``chi``.
    weyl_area : float
        The plain Weyl-slope estimate ``4π / slope`` (the paper's "slope of the
        fitting line ≈ 4π/A"), for comparison.
    window : tuple of float
        The range of t over all fits.
    n_eigenvalues : int
        Eigenvalues used (including zero modes).
    fem_degree : int or None
        Degree p whose error column was fitted (None: the eigenvalues were taken as exact).
    """

    area: Estimate
    boundary_length: Estimate | None
    constant_term: Estimate
    euler_characteristic: Estimate
    chi: int
    chi_confident: bool
    weyl_area: float
    window: tuple[float, float]
    n_eigenvalues: int = 0
    fem_degree: int | None = None

    def to_dict(self) -> dict:
        """The JSON form written by ``shapedna invariants --output``."""
        out = {"area": self.area.to_dict(), "euler_characteristic": self.euler_characteristic.to_dict()}
        if self.boundary_length is not None:
            out["boundary_length"] = self.boundary_length.to_dict()
        out["chi_rounded"] = self.chi
        out["chi_confident"] = self.chi_confident
        out["constant_term"] = self.constant_term.to_dict()
        out["weyl_area"] = self.weyl_area
        out["window"] = list(self.window)
        out["n_eigenvalues"] = self.n_eigenvalues
        out["fem_degree"] = self.fem_degree
        return out


def discrete_constant_term(shape: Shape) -> float | None:
    """The c₀ of the discrete shape itself (a mesh's cone sum), else ``None``: ``shape.discrete_constant_term()``.

    See :func:`shapedna.geometry.mesh.subdivision.cone_constant_term`; for a
    polygon's mesh that is its corner term.
    """
    return shape.discrete_constant_term()


def _robust(values: np.ndarray) -> Estimate:
    """Median of the fits with 3 × their MAD-based standard deviation (robust to one over-fitted window)."""
    med = float(np.median(values))
    return Estimate(med, float(3 * 1.4826 * np.median(np.abs(values - med))))


def weyl_area(eigenvalues: np.ndarray, n_zero: int = 0) -> float:
    """``4π / c`` with ``c`` the least-squares slope through the origin of ``λ_i`` against ``i`` (non-zero ones)."""
    lam = np.asarray(eigenvalues, dtype=np.float64)[n_zero:]
    i = np.arange(1, len(lam) + 1, dtype=np.float64)
    return float(4 * np.pi * (i @ i) / (i @ lam))


def heat_trace_invariants(
    spectrum: Spectrum | np.ndarray,
    *,
    boundary: str | None = None,
    closed: bool | None = None,
    fem_degree: int | None = None,
) -> SurfaceInvariants:
    """Area, boundary length and Euler characteristic of a surface from its lowest eigenvalues.

    Parameters
    ----------
    spectrum : Spectrum or array
        Enough eigenvalues that ``t = 8/λ_k`` is small against the squared
        radius of curvature: 200 for a unit sphere or disk, 300–400 for a
        torus with R=2, r=1, 500 and more for larger surfaces (area × curvature²
        decides).  A finite-element spectrum needs ~20 DOFs per eigenvalue
        with P3, or the upper eigenvalues are too high.
    boundary, closed : optional
        Needed only for a bare array: ``"dirichlet"``/``"neumann"`` and whether
        the surface has no boundary.
    fem_degree : int, optional
        For a bare array of finite-element eigenvalues: the element degree p,
        whose error column is then fitted.  A :class:`Spectrum` brings its own
        degree; a bare array without it is taken as exact.

    Raises
    ------
    ValueError
        Fewer than 20 eigenvalues, a solid's spectrum, or a bare array without ``boundary``/``closed``.
    """
    if isinstance(spectrum, Spectrum):
        if spectrum.dim != 2:
            raise ValueError("heat_trace_invariants handles surfaces (dim 2); use solid_heat_trace_invariants")
        lam = np.asarray(spectrum.eigenvalues, dtype=np.float64)
        boundary = spectrum.boundary
        closed = not spectrum.has_boundary
        n_zero = spectrum.n_zero_modes
        fem_degree = spectrum.degree
    else:
        if boundary is None or closed is None:
            raise ValueError("for a bare eigenvalue array give boundary= and closed=")
        lam = np.sort(np.asarray(spectrum, dtype=np.float64))
        dirichlet, _ = problem_kind(boundary, not closed, 1)
        n_zero = 0 if dirichlet else int(np.sum(lam < 1e-9 * lam[-1]))  # components unknown: by threshold
    if len(lam) < 20:
        raise ValueError(f"{len(lam)} eigenvalues are too few to read the heat trace; compute at least 100")
    if fem_degree is not None and not (isinstance(fem_degree, int | np.integer) and fem_degree >= 1):
        raise ValueError(f"fem_degree must be a positive integer (the element degree), got {fem_degree!r}")
    lam = np.maximum(lam, 0.0)  # round-off negatives of the zero modes
    sign = -1.0 if boundary == "dirichlet" else 1.0
    values, bounds, window = exact_estimates(lam, sign=sign, closed=bool(closed), fem_degree=fem_degree)
    estimates = [Estimate(float(v), float(u)) for v, u in zip(values, bounds, strict=True)]
    area, c0 = estimates[0], estimates[-1]
    length = None if closed else estimates[1]
    chi = Estimate(6 * c0.value, 6 * c0.uncertainty)
    rounded = round(chi.value)
    confident = abs(chi.value - rounded) + chi.uncertainty < 0.5
    logger.debug("heat trace: 6c0 = %.4g ± %.2g", chi.value, chi.uncertainty)
    return SurfaceInvariants(
        area=area,
        boundary_length=length,
        constant_term=c0,
        euler_characteristic=chi,
        chi=rounded,
        chi_confident=confident,
        weyl_area=weyl_area(lam, n_zero),
        window=window,
        n_eigenvalues=len(lam),
        fem_degree=None if fem_degree is None else int(fem_degree),
    )


@dataclass(frozen=True)
class SolidInvariants:
    """Volume and boundary surface area of a solid estimated from its spectrum."""

    volume: Estimate
    surface_area: Estimate
    window: tuple[float, float]

    def to_dict(self) -> dict:
        """The JSON form written by ``shapedna invariants --output``."""
        return {"volume": self.volume.to_dict(), "surface_area": self.surface_area.to_dict()}


def _fit_solid(lam: np.ndarray, t: np.ndarray, sign: float, extra: int) -> np.ndarray:
    from scipy.special import gammainc

    big = lam[-1]
    z = np.exp(-np.outer(t, lam)).sum(axis=1)
    cols = [
        gammainc(1.5, big * t) / (4 * np.pi * t) ** 1.5,
        sign * (1 - np.exp(-big * t)) / (16 * np.pi * t),
        gammainc(0.5, big * t) / np.sqrt(t),  # the curvature term, with its own Weyl tail (N ∝ √λ)
    ]
    cols += [t ** (j / 2) for j in range(extra)]  # 1, t^(1/2), ...
    m = np.column_stack(cols) / z[:, None]
    norms = np.linalg.norm(m, axis=0)
    coef, *_ = np.linalg.lstsq(m / norms, np.ones_like(t), rcond=None)
    return coef / norms


def solid_heat_trace_invariants(eigenvalues: np.ndarray, *, boundary: str) -> SolidInvariants:
    """Volume and surface area of a solid from ``Z(t) = V/(4πt)^(3/2) ∓ S/(16πt) + c t^(-1/2) + …``.

    The tail beyond λ_k is the two-term Weyl integral, ``V P(3/2, Λt)/(4πt)^(3/2)``
    and ``∓ S (1 − e^(−Λt))/(16πt)``; windows and uncertainties as for surfaces.
    """
    lam = np.maximum(np.sort(np.asarray(eigenvalues, dtype=np.float64)), 0.0)
    if len(lam) < 20:
        raise ValueError(f"{len(lam)} eigenvalues are too few to read the heat trace; compute at least 100")
    sign = -1.0 if boundary == "dirichlet" else 1.0
    fits = []
    for a in WINDOWS:
        t = np.geomspace(a / lam[-1], 10 * a / lam[-1], 80)
        fits += [_fit_solid(lam, t, sign, extra)[:2] for extra in SOLID_EXTRA_TERMS]
    arr = np.array(fits)
    return SolidInvariants(_robust(arr[:, 0]), _robust(arr[:, 1]), (WINDOWS[0] / lam[-1], 10 * WINDOWS[-1] / lam[-1]))
