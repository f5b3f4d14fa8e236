"""The log-fingerprint of one spectrum and the bounds of its exact values: the same-shape rule's intervals.

Every exact eigenvalue lies in ``[λ − κe, λ − e]`` (see :mod:`shapedna.fingerprint.decision`);
the normalization's scale is monotone in every eigenvalue, so interval arithmetic on
``g_i = log F_i`` takes it at the ends of those intervals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..solve import Spectrum
from .reliability import safety_factor, smooth_geometry

__all__ = [
    "DECIDABLE_NORMALIZATIONS",
    "DEFAULT_NORMALIZATION",
    "ROUNDOFF",
    "LogBounds",
    "error_reach",
    "has_error_bounds",
    "log_bounds",
    "missing_bounds",
]

#: Relative accuracy of every computed eigenvalue (eigensolver and round-off).
ROUNDOFF = 1e-9
#: The normalizations with interval bounds (``spectral-area`` goes through a fit and has none).
DECIDABLE_NORMALIZATIONS = ("first", "slope", "area", "none")
#: The one default normalization of ``db query``, ``identify``, ``compare`` and ``mds``.
DEFAULT_NORMALIZATION = "first"


@dataclass(frozen=True)
class LogBounds:
    """``log`` of the fingerprint values of one spectrum, with their bounds (see the module docstring).

    Attributes
    ----------
    value : (n,) array
        From the computed eigenvalues.
    lo, hi : (n,) arrays
        Bounds of the exact values; ``None`` when the spectrum has no error estimates.
    eigenvalues, errors : (n,) arrays
        The non-zero eigenvalues compared and their estimates (zeros if none).
    """

    value: np.ndarray
    lo: np.ndarray | None
    hi: np.ndarray | None
    eigenvalues: np.ndarray
    errors: np.ndarray

    @property
    def bounded(self) -> bool:
        """Whether the spectrum has bounds (error estimates, or exact eigenvalues)."""
        return self.lo is not None


def has_error_bounds(spectrum: Spectrum) -> bool:
    """Whether the rule can bound the spectrum's exact eigenvalues: exact values, or estimates of a degree whose
    safety factor κ was measured on such geometry (:func:`~shapedna.fingerprint.reliability.safety_factor`)."""
    if spectrum.exact:
        return True
    if spectrum.errors is None or spectrum.degree is None:
        return False
    return math.isfinite(safety_factor(spectrum.degree, smooth_geometry(spectrum)))


def error_reach(
    eigenvalues: np.ndarray, errors: np.ndarray | None, n_zero: int | np.ndarray, safety: float | np.ndarray
) -> float | np.ndarray:
    """How far, in log space, the spectrum's exact eigenvalues may lie from its computed ones: ``ρ``.

    ``ρ = max_i log(λ_i / (λ_i − κe_i))`` over the non-zero values, plus the round-off terms of
    :func:`log_bounds`.  Each end of every log-fingerprint interval of every decidable
    normalization then lies within ``ρ`` of the computed value (the lower end: the value's own
    ``log λ_i − log L_i`` and the scale at the upper ends, ≤ round-off; the upper end: the scale at
    the lower ends, ``log s(L) − log s(λ) ≤ max_j log(λ_j/L_j)`` for ``first`` and ``slope``, 0 for
    ``area`` and ``none``), so ``dmin_i ≥ |δ_i| − ρ_a − ρ_b`` and, by the triangle inequality of
    the RMS, the rule's ``T_low ≥ T − ρ_a − ρ_b``.  ``inf`` without estimates or where ``κe ≥ λ``;
    round-off only for exact values (zero errors).  Used to exclude stored shapes from
    identification without deciding each (:meth:`shapedna.store.queries.QueryMixin.unexcluded`).

    ``eigenvalues`` and ``errors`` may be ``(m, k)`` rows, with ``n_zero`` and ``safety`` per row:
    then one ``ρ`` per row.
    """
    if errors is None:
        return math.inf
    lam = np.atleast_2d(np.asarray(eigenvalues, dtype=np.float64))
    e = np.maximum(np.atleast_2d(np.asarray(errors, dtype=np.float64)), 0.0)
    m, k = lam.shape
    if k == 0:  # no values: nothing is bounded
        return math.inf if np.ndim(eigenvalues) == 1 else np.full(m, math.inf)
    kappa = np.broadcast_to(np.asarray(safety, dtype=np.float64), (m,))
    nonzero = np.arange(k)[None, :] >= np.broadcast_to(np.asarray(n_zero), (m,))[:, None]
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        lower = lam - np.where(np.isfinite(kappa), kappa, 0.0)[:, None] * e
        good = np.where(nonzero, np.isfinite(lam) & np.isfinite(e) & (lower > 0), True).all(axis=1)
        good &= nonzero.any(axis=1) & np.isfinite(kappa)
        ratio = np.where(nonzero & (lower > 0), lam / np.where(lower > 0, lower, 1.0), 1.0)
        reach = np.where(good, np.log(ratio).max(axis=1) + 3 * ROUNDOFF, math.inf)
    return float(reach[0]) if np.ndim(eigenvalues) == 1 else reach


def missing_bounds(spectrum: Spectrum) -> str:
    """Why ``spectrum`` has no error bounds, and the remedy (for the error messages of the rule's users)."""
    if spectrum.degree is None:
        return (
            "states neither an element degree nor that its eigenvalues are exact (another tool's values?), so "
            "nothing bounds its exact eigenvalues: recompute it with shapedna (error estimates on), or mark exact "
            'eigenvalues with "exact": true (JSON) / Exact: yes (.ev)'
        )
    if spectrum.errors is not None:
        return (
            f"is of degree {spectrum.degree} on geometry that is not smooth, where no safety factor of its "
            "estimates was measured (P1–P4 only), so they bound nothing: compute it at degree 4 or lower"
        )
    return "has no error estimates; compute it with estimate_errors=True (CLI: --estimate-errors)"


def _exact(spectrum: Spectrum) -> bool:
    """A spectrum of exact eigenvalues (:attr:`Spectrum.exact`; values of unknown discretization are not)."""
    return spectrum.exact


def _log_scale(lam: np.ndarray, normalization: str, spectrum: Spectrum) -> float:
    """``log s`` of the normalization's scale for eigenvalues ``lam`` (first/slope depend on them)."""
    if normalization == "first":
        return -math.log(lam[0])
    if normalization == "slope":
        i = np.arange(1, len(lam) + 1, dtype=np.float64)
        return math.log(i @ i) - math.log(lam @ i)
    if normalization == "area":
        return (2.0 / spectrum.dim) * math.log(spectrum.measure)
    return 0.0


def log_bounds(
    spectrum: Spectrum, n: int, *, normalization: str = DEFAULT_NORMALIZATION, safety: float | None = None
) -> LogBounds:
    """The log-fingerprint of ``spectrum`` (``n`` values after the zero modes) and the bounds of its exact values.

    Raises
    ------
    ValueError
        A normalization without bounds, fewer than ``n`` non-zero eigenvalues, or
        an ``area`` normalization without the measure.
    """
    if normalization not in DECIDABLE_NORMALIZATIONS:
        raise ValueError(
            f"the same-shape rule needs a normalization with error bounds ({', '.join(DECIDABLE_NORMALIZATIONS)}), "
            f"not {normalization!r}"
        )
    z = spectrum.n_zero_modes
    lam = np.asarray(spectrum.eigenvalues, dtype=np.float64)[z : z + n]
    if len(lam) < n or n < 1:
        raise ValueError(f"cannot compare {n} values: the spectrum has {spectrum.n_nonzero} non-zero eigenvalues")
    if not np.all(lam > 0) or not np.all(np.isfinite(lam)):
        raise ValueError("the spectrum's non-zero eigenvalues are not all positive and finite")
    if normalization == "area" and not (np.isfinite(spectrum.measure) and spectrum.measure > 0):
        raise ValueError("area normalization needs the spectrum's measure (area or volume)")
    value = np.log(lam) + _log_scale(lam, normalization, spectrum)
    given = None if spectrum.errors is None else np.maximum(np.asarray(spectrum.errors, float)[z : z + n], 0.0)
    if _exact(spectrum):
        e = np.zeros(n)
    elif given is None or spectrum.degree is None:  # no estimates, or estimates of an unknown method (no κ)
        return LogBounds(value, None, None, lam, np.zeros(n) if given is None else given)
    else:
        e = given
    if safety is None:
        safety = safety_factor(spectrum.degree, smooth_geometry(spectrum))
    if not math.isfinite(safety):  # a degree whose estimates were never measured on this geometry
        return LogBounds(value, None, None, lam, e)
    upper = (lam - e) * (1 + ROUNDOFF)
    lower = np.maximum(lam - safety * e, lam * 1e-300) * (1 - ROUNDOFF)
    # the scale is monotone (decreasing) in every eigenvalue: its extremes are at the interval's ends
    lo = np.log(lower) + _log_scale(upper, normalization, spectrum)
    hi = np.log(upper) + _log_scale(lower, normalization, spectrum)
    if normalization == "first":  # g_1 = log(Λ_1/Λ_1) = 0 exactly
        lo[0] = hi[0] = value[0] = 0.0
    return LogBounds(value, lo, hi, lam, e)
