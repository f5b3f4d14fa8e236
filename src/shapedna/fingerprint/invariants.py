"""Geometry read off the spectrum: area, boundary length and Euler characteristic from the heat trace.

For a surface, the heat trace ``Z(t) = Σ e^(−λ_i t)`` has the small-t expansion

    Z(t) = A/(4πt) ∓ L/(8√(πt)) + c₀ + c₁√t + c₂t + …     (− Dirichlet, + Neumann)

with ``c₀ = χ/6`` for closed surfaces and domains with smooth boundary, and
``c₀ = Σ (π² − α²)/(24πα)`` over the corners α of a polygon.  Only the lowest
k eigenvalues are known, so the tail ``Σ_{i>k} e^(−λ_i t)`` is replaced by its
two-term Weyl approximation ``∫_Λ^∞ e^(−λt) dN(λ)`` with
``N(λ) ≈ Aλ/4π ∓ L√λ/4π`` and ``Λ = λ_k``; the unknowns then enter linearly:

    Σ_{i≤k} e^(−λ_i t) ≈ A (1 − e^(−Λt))/(4πt) ∓ L erf(√(Λt))/(8√(πt)) + c₀ + Σ_j c_j t^(j/2).

This is fitted by least squares (relative residuals) on windows
``t ∈ [a/Λ, 10a/Λ]`` for ``a ∈ {12, 15, 18}`` with one to three correction terms;
each invariant is the median of the nine fits and its uncertainty three times
their robust (MAD-based) standard deviation.  Measured on 1000 exact eigenvalues
(disk, square, rectangle, sphere, flat torus): area within 4e-6, boundary
length within 4e-5, χ within 0.006.  The window starts at 12/λ_k, so the
expansion must already hold there: with a few hundred eigenvalues of a
curved or thin surface it does not, and the reported uncertainty says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..solve import Spectrum

__all__ = [
    "Estimate",
    "SolidInvariants",
    "SurfaceInvariants",
    "heat_trace_invariants",
    "solid_heat_trace_invariants",
    "weyl_area",
]

WINDOWS = (12.0, 15.0, 18.0)
EXTRA_TERMS = (1, 2, 3)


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
        c₀ of the heat trace.
    euler_characteristic : Estimate
        ``6 c₀`` — the Euler characteristic for closed surfaces and smooth
        boundaries; for polygons ``6 c₀`` is the corner term instead.
    chi : int
        ``6 c₀`` rounded.
    chi_confident : bool
        Whether the rounding is unambiguous (``6 c₀`` within 0.2 of an integer
        with an uncertainty below 0.2).
    weyl_area : float
        The plain Weyl-slope estimate ``4π / slope`` (the paper's "slope of the
        fitting line ≈ 4π/A"), for comparison.
    window : tuple of float
        The range of t over all fits.
    """

    area: Estimate
    boundary_length: Estimate | None
    constant_term: Estimate
    euler_characteristic: Estimate
    chi: int
    chi_confident: bool
    weyl_area: float
    window: tuple[float, float]

    def to_dict(self) -> dict:
        """The JSON form written by ``shapedna invariants --output``."""
        out = {"area": self.area.to_dict(), "euler_characteristic": self.euler_characteristic.to_dict()}
        if self.boundary_length is not None:
            out["boundary_length"] = self.boundary_length.to_dict()
        out["chi_rounded"] = self.chi
        out["chi_confident"] = self.chi_confident
        out["constant_term"] = self.constant_term.to_dict()
        out["weyl_area"] = self.weyl_area
        return out


def _robust(values: np.ndarray) -> Estimate:
    """Median of the fits with 3 × their MAD-based standard deviation (robust to one over-fitted window)."""
    med = float(np.median(values))
    return Estimate(med, float(3 * 1.4826 * np.median(np.abs(values - med))))


def weyl_area(eigenvalues: np.ndarray, n_zero: int = 0) -> float:
    """``4π / c`` with ``c`` the least-squares slope through the origin of ``λ_i`` against ``i`` (non-zero ones)."""
    lam = np.asarray(eigenvalues, dtype=np.float64)[n_zero:]
    i = np.arange(1, len(lam) + 1, dtype=np.float64)
    return float(4 * np.pi * (i @ i) / (i @ lam))


def _fit(lam: np.ndarray, t: np.ndarray, sign: float, closed: bool, extra: int) -> np.ndarray:
    from scipy.special import erf

    big = lam[-1]
    z = np.exp(-np.outer(t, lam)).sum(axis=1)
    cols = [(1 - np.exp(-big * t)) / (4 * np.pi * t)]
    if not closed:
        cols.append(sign * erf(np.sqrt(big * t)) / (8 * np.sqrt(np.pi * t)))
    cols.append(np.ones_like(t))
    cols += [t ** (j / 2) for j in range(1, extra + 1)]
    m = np.column_stack(cols) / z[:, None]
    norms = np.linalg.norm(m, axis=0)
    coef, *_ = np.linalg.lstsq(m / norms, np.ones_like(t), rcond=None)
    return coef / norms


def heat_trace_invariants(
    spectrum: Spectrum | np.ndarray, *, boundary: str | None = None, closed: bool | None = None
) -> SurfaceInvariants:
    """Area, boundary length and Euler characteristic of a surface from its lowest eigenvalues.

    Parameters
    ----------
    spectrum : Spectrum or array
        At least ~200 eigenvalues for useful accuracy (1000 give area to 1e-6).
    boundary, closed : optional
        Needed only for a bare array: ``"dirichlet"``/``"neumann"`` and whether
        the surface has no boundary.
    """
    if isinstance(spectrum, Spectrum):
        if spectrum.dim != 2:
            raise ValueError("heat_trace_invariants handles surfaces (dim 2)")
        lam = np.asarray(spectrum.eigenvalues, dtype=np.float64)
        boundary = spectrum.boundary
        closed = not spectrum.has_boundary
        n_zero = 0 if (boundary == "dirichlet" and not closed) else spectrum.n_components
    else:
        if boundary is None or closed is None:
            raise ValueError("for a bare eigenvalue array give boundary= and closed=")
        lam = np.sort(np.asarray(spectrum, dtype=np.float64))
        n_zero = int(np.sum(lam < 1e-9 * lam[-1])) if (closed or boundary == "neumann") else 0
    if len(lam) < 20:
        raise ValueError(f"{len(lam)} eigenvalues are too few to read the heat trace; compute at least 100")
    lam = np.maximum(lam, 0.0)  # round-off negatives of the zero modes
    sign = -1.0 if boundary == "dirichlet" else 1.0
    fits = []
    for a in WINDOWS:
        t = np.geomspace(a / lam[-1], 10 * a / lam[-1], 80)
        for extra in EXTRA_TERMS:
            fits.append(_fit(lam, t, sign, bool(closed), extra))
    fits_arr = np.array([f[: (2 if closed else 3)] for f in fits])  # area, [length], c0

    area = _robust(fits_arr[:, 0])
    length = None if closed else _robust(fits_arr[:, 1])
    c0 = _robust(fits_arr[:, 1 if closed else 2])
    chi = Estimate(6 * c0.value, 6 * c0.uncertainty)
    rounded = round(chi.value)
    confident = abs(chi.value - rounded) < 0.2 and chi.uncertainty < 0.2
    return SurfaceInvariants(
        area=area,
        boundary_length=length,
        constant_term=c0,
        euler_characteristic=chi,
        chi=rounded,
        chi_confident=confident,
        weyl_area=weyl_area(lam, n_zero),
        window=(WINDOWS[0] / lam[-1], 10 * WINDOWS[-1] / lam[-1]),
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
        fits += [_fit_solid(lam, t, sign, extra)[:2] for extra in EXTRA_TERMS]
    arr = np.array(fits)
    return SolidInvariants(_robust(arr[:, 0]), _robust(arr[:, 1]), (WINDOWS[0] / lam[-1], 10 * WINDOWS[-1] / lam[-1]))
