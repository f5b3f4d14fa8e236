"""Same shape, different shapes, or undetermined: the one decision rule behind ``identify``, ``verify`` and ``compare``.

What the error estimates bound
------------------------------
A spectrum computed with error estimates carries ``e_i = λ_i(P_p) − λ_i(P_{p+1})``
from the same cells.  The spaces are nested and conforming, so by the min–max
principle ``λ_i(P_p) ≥ λ_i(P_{p+1}) ≥ Λ_i``, the exact i-th eigenvalue of the
discretized geometry: ``U_i = λ_i − e_i`` is an *upper* bound of ``Λ_i`` (up to
the eigensolver's accuracy, :data:`ROUNDOFF`).  If the degree-(p+1) error is at
most ``1 − 1/κ`` of the degree-p one (the saturation assumption, with ``κ =``
:data:`SAFETY` taken from the measured reliability of the estimates,
``benchmarks/results/estimate-reliability.md``), then ``λ_i − Λ_i ≤ κ e_i`` and
``L_i = λ_i − κ e_i`` is a lower bound.  κ = 2.8 for P1, 7 for P2, 190 for P3 and 680 for P4
on meshes and anything not known to be smooth (:data:`SAFETY_BY_DEGREE`; the largest ratios
measured on real meshes were 1.87 and 4.69 at P1 and P2 — meshes with sharp vertices, whose
singular eigenfunctions make raising the degree on fixed cells converge slowly — and 125.7 and
452 at P3 and P4 on a coarse CAD-like mesh), none above P4 (the estimates bound nothing); 2 and
1.75 on smooth exact geometry (:data:`SMOOTH_SAFETY_BY_DEGREE`, measured 1.34 and 1.15, and 1.07
and 1.04 at P3 and P4; :func:`smooth_geometry`).  So every exact eigenvalue lies in
``[L_i, U_i]`` — a one-sided interval of width ``(κ − 1) e_i``.  Exact eigenvalues
(:attr:`Spectrum.exact`) have ``L = U = λ``.

How two spectra combine
-----------------------
A fingerprint value is ``F_i = Λ_i · s`` with the scale ``s`` of the
normalization (``first``: ``1/Λ_1``; ``slope``: ``Σ j² / Σ j Λ_j``, decreasing in
every ``Λ_j``; ``area``: the measure; ``none``: 1).  Interval arithmetic on
``g_i = log F_i`` gives ``g_i ∈ [lo_i, hi_i]`` for each shape (for ``first``
``g_1 = 0`` exactly).  For shapes ``a`` and ``b`` the true difference
``δ_i = g_i^a − g_i^b`` lies in ``[lo^a − hi^b, hi^a − lo^b]``, so ``|δ_i|`` lies
in ``[dmin_i, dmax_i]``.  The distance of the two shapes is the RMS of the
log-differences over the pair's common values (comparable across pairs of
different lengths; for small differences it is the RMS relative difference)::

    T = sqrt(mean_i δ_i²),      T_low = rms(dmin) ≤ T ≤ rms(dmax) = T_high.

When two shapes count as the same
---------------------------------
When ``T ≤ τ``: their normalized eigenvalues agree to ``τ`` (RMS relative).
The verdict is

* **same** when ``T_high ≤ τ`` (and at least ``min_values`` values are
  compared): whatever the exact eigenvalues are within the bounds, the shapes
  are the same to ``τ``;
* **different** when ``T_low > τ``: whatever they are, the shapes differ by
  more than ``τ``;
* **undetermined** otherwise: the bounds are too wide to decide.  The
  decision then says by which factor the budgets would have to shrink (the
  centres of the intervals held fixed), and what mesh size or degree would
  give that (errors fall like ``h^(2p)``; at degree ``q`` the relative error is
  predicted as ``(e/λ)^(q/p)`` from the a-priori rate ``(λh²)^p``).

A large error can therefore never make two shapes "the same": it widens
``[T_low, T_high]`` and gives *undetermined*.  A computed spectrum without
error estimates has no bounds at all (``T_low = 0``, ``T_high = ∞``): it is
neither "same" nor "different", only a proof from the geometry decides.  (An
earlier rule let ``T_low`` borrow the other spectrum's relative widths; a P1
row of cow.off stored without estimates was then "different" from a P3
computation of the very same mesh — computed distance 0.0126, "at least"
0.0109 > τ — a false "no copy".)

A proof from the geometry
-------------------------
When the two shapes are meshes with a verified cell-for-cell map (a moved,
mirrored, scaled, renumbered or midpoint-subdivided copy:
:mod:`shapedna.geometry.mesh.correspondence`), the map's distortion proves
``c_lo ≤ Λ_i^a/Λ_i^b ≤ c_hi`` for every exact eigenvalue (min–max, no error
estimate involved) — a :class:`RatioBound`.  In log-fingerprint space that is
``δ_i ∈ [log c_lo − log c_hi, log c_hi − log c_lo]`` for ``first`` and
``slope``, ``[log c_lo, log c_hi]`` for ``none`` (plus the exact
``(2/d)·log(|a|/|b|)`` for ``area``); :func:`decide` intersects it with the
spectral interval (both are proven, so the truth is in both) and decides on
the intersection.  For an exact copy ``c_hi/c_lo − 1`` is about 10⁻⁹, so the
pair is "same" however wide the spectra's error bounds, and a spectrum stored
without estimates may then be "same" too: the proof does not rest on it.
Vertex noise distorts the worst cells (slivers) by percents, which leaves the
spectral bounds to decide.

``τ`` is :data:`SAME_SHAPE_TOLERANCE` (1 %) for identification of copies — every
disguise a copier applies without changing the surface (rigid motion, scale,
renumbering, subdivision, vertex noise of 10⁻³ edge lengths: ``T`` < 10⁻⁴)
is far inside it, while a 1 % stretch of a sphere gives ``T`` = 0.59 % and
distinct real shapes are tens of percent apart — and
:data:`PRESERVED_TOLERANCE` (0.1 %) for the quality check of a conversion
(``verify``), which must see a 1 % stretch as a change.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ..solve import Spectrum
from .bounds import DECIDABLE_NORMALIZATIONS, DEFAULT_NORMALIZATION, ROUNDOFF, LogBounds, log_bounds, missing_bounds
from .ratio_bound import RatioBound
from .reliability import (
    MAX_BOUNDED_DEGREE,
    SAFETY,
    SAFETY_BY_DEGREE,
    SMOOTH_SAFETY_BY_DEGREE,
    safety_factor,
    smooth_geometry,
)

logger = logging.getLogger(__name__)

__all__ = [
    "DECIDABLE_NORMALIZATIONS",
    "DEFAULT_NORMALIZATION",
    "MIN_VALUES",
    "PRESERVED_TOLERANCE",
    "ROUNDOFF",
    "SAFETY",
    "SAFETY_BY_DEGREE",
    "SAME_SHAPE_TOLERANCE",
    "SMOOTH_SAFETY_BY_DEGREE",
    "Decision",
    "LogBounds",
    "RatioBound",
    "compared_length",
    "decide",
    "log_bounds",
    "safety_factor",
    "smooth_geometry",
]

#: τ of identification: normalized spectra within 1 % (RMS relative) are the same shape.
SAME_SHAPE_TOLERANCE = 1e-2
#: τ of ``verify``: a conversion preserves the shape when its spectrum is within 0.1 % (RMS relative).
PRESERVED_TOLERANCE = 1e-3
#: Fewest informative fingerprint values on which two shapes may be called the same (the paper identified
#: 1000 random B-spline patches uniquely with 11 values; a sphere and a torus agree on their first two).
MIN_VALUES = 10


def compared_length(*counts: int, n: int | None = None) -> int:
    """How many fingerprint values two (or more) spectra are compared on: the one length rule.

    Parameters
    ----------
    *counts : int
        The non-zero eigenvalue counts of the spectra (:attr:`Spectrum.n_nonzero`).
    n : int, optional
        The user's choice; it is capped at what every spectrum has.

    Returns
    -------
    int
        ``min(n, *counts)`` — all values the pair has in common when ``n`` is
        not given, never a store-wide minimum.
    """
    common = min(counts) if counts else 0
    return common if n is None else min(int(n), common)


@dataclass(frozen=True)
class Decision:
    """Result of :func:`decide` for one pair of spectra.

    Attributes
    ----------
    verdict : {"same", "different", "undetermined"}
    n : int
        Fingerprint values compared.
    normalization : str
    tolerance : float
        τ: the distance up to which the shapes count as the same.
    distance : float
        RMS log-difference of the computed fingerprints.
    low, high : float
        ``T_low`` and ``T_high``: bounds of the distance of the exact spectra
        (``high`` is ``inf`` when a spectrum has no error estimates).
    worst : dict
        The value that decided (largest ``dmax`` for "same", largest ``dmin`` for
        "different", widest for "undetermined"): its 1-based index among the
        non-zero eigenvalues, both eigenvalues and both error estimates.
    reason : str
        Which part of the rule gave the verdict.
    resolution : dict or None
        For "undetermined": what would decide (see :func:`decide`).
    bounded : tuple of bool
        Whether each spectrum had error bounds.
    """

    verdict: str
    n: int
    normalization: str
    tolerance: float
    distance: float
    low: float
    high: float
    worst: dict
    reason: str
    resolution: dict | None = None
    bounded: tuple[bool, bool] = (True, True)
    notes: tuple[str, ...] = field(default_factory=tuple)
    mesh_map: str | None = None
    safety: tuple[float, float] = (1.0, 1.0)

    @property
    def largest_safety(self) -> float | None:
        """The larger κ of the two spectra (``None`` when one has no measured κ: its estimates bound nothing)."""
        worst = max(self.safety)
        return None if math.isinf(worst) else worst

    def to_dict(self) -> dict:
        """JSON-ready data."""
        return {
            "verdict": self.verdict,
            "n": self.n,
            "normalization": self.normalization,
            "tolerance": self.tolerance,
            "distance": self.distance,
            "distance_low": self.low,
            "distance_high": None if math.isinf(self.high) else self.high,
            "worst": dict(self.worst),
            "reason": self.reason,
            "resolution": self.resolution,
            "error_bounds": list(self.bounded),
            "mesh_map": self.mesh_map,
            "notes": list(self.notes),
            "safety_factors": [None if math.isinf(x) else x for x in self.safety],
        }


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else 0.0


def _signed(a: LogBounds, b: LogBounds, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of ``δ_i = g_i^a − g_i^b``; the intervals' half-widths scaled by ``scale`` about their centres."""
    ca, wa = (a.lo + a.hi) / 2, (a.hi - a.lo) / 2 * scale
    cb, wb = (b.lo + b.hi) / 2, (b.hi - b.lo) / 2 * scale
    return (ca - wa) - (cb + wb), (ca + wa) - (cb - wb)


def _magnitude(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``dmin``, ``dmax``: bounds of ``|δ_i|`` from bounds of ``δ_i``."""
    return np.maximum(0.0, np.maximum(low, -high)), np.maximum(np.abs(low), np.abs(high))


def _spread(a: LogBounds, b: LogBounds, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """``dmin``, ``dmax`` per value; the intervals' half-widths scaled by ``scale`` about their centres."""
    return _magnitude(*_signed(a, b, scale))


def decide(
    a: Spectrum,
    b: Spectrum,
    *,
    normalization: str = DEFAULT_NORMALIZATION,
    n: int | None = None,
    tolerance: float = SAME_SHAPE_TOLERANCE,
    min_values: int = MIN_VALUES,
    safety: float | None = None,
    ratio: RatioBound | None = None,
) -> Decision:
    """Same shape, different shapes, or undetermined (see the module docstring for the rule and its claims).

    Parameters
    ----------
    a, b : Spectrum
        Of the same problem kind (:attr:`Spectrum.problem`).
    normalization : str
        One of :data:`DECIDABLE_NORMALIZATIONS`.
    n : int, optional
        Values compared (:func:`compared_length`: default all the pair has in common).
    tolerance : float
        τ.
    min_values : int
        Fewest informative values for "same" (with fewer, at most "undetermined"; default
        :data:`MIN_VALUES`, for ``identify``, ``verify`` and ``compare`` alike).
    safety : float, optional
        κ (default :func:`safety_factor` of each spectrum's degree).
    ratio : RatioBound, optional
        Proven bounds of ``Λ_i(a)/Λ_i(b)`` (a mesh map), intersected with the spectra's:
        with one, a pair can be "same" whatever the spectra's error estimates.

    Returns
    -------
    Decision
        ``resolution`` (undetermined only, when both spectra have bounds) holds
        ``budget_factor`` (by which both bounds must shrink), ``mesh_size_factor``
        and ``dof_factor`` (at the same degree, errors ∝ h^(2p)) and ``degree``
        (the lowest degree predicted to decide on the same cells, or None beyond 8).
    """
    if a.problem != b.problem:
        raise ValueError(f"cannot compare spectra of different problems ({a.problem} and {b.problem})")
    if tolerance < 0:
        raise ValueError(f"tolerance must be ≥ 0, got {tolerance}")
    n = compared_length(a.n_nonzero, b.n_nonzero, n=n)
    if n < 1:
        raise ValueError("no non-zero eigenvalues in common to compare")
    ga = log_bounds(a, n, normalization=normalization, safety=safety)
    gb = log_bounds(b, n, normalization=normalization, safety=safety)
    informative = n - 1 if normalization == "first" else n
    distance = _rms(ga.value - gb.value)
    bounded = (ga.bounded, gb.bounded)
    if all(bounded):
        dmin, dmax = _spread(ga, gb)
        high = _rms(dmax)
    else:  # a spectrum without error estimates: its exact eigenvalues are bounded by nothing
        dmin, dmax, high = np.zeros(n), np.full(n, np.inf), math.inf
    notes: tuple[str, ...] = ()
    if ratio is not None:
        geo_lo, geo_hi = ratio.log_interval(normalization, n, a, b)
        if all(bounded):
            lo_s, hi_s = _signed(ga, gb)
            lo_i, hi_i = np.maximum(lo_s, geo_lo), np.minimum(hi_s, geo_hi)
            clash = lo_i > hi_i
            if clash.any():  # a proof and the estimates disagree: one of them is not of these spectra
                proof = ratio.evidence or "the mesh map"
                notes = (
                    f"the error bounds of {int(clash.sum())} values contradict {proof}: the map may not be of "
                    "the meshes these spectra were computed from, or the estimates fail; nothing is proven",
                )
                logger.warning("%s", notes[0])
        else:
            lo_i, hi_i = geo_lo, geo_hi
            clash = np.zeros(n, dtype=bool)
        if clash.any():
            dmin, dmax, high = np.zeros(n), np.full(n, np.inf), math.inf
        else:
            dmin, dmax = _magnitude(lo_i, hi_i)
            high = _rms(dmax)
    low = _rms(dmin)
    few = informative < min_values and high <= tolerance  # finer spectra would not decide: more values would
    if low > tolerance:
        verdict, pick = "different", int(np.argmax(dmin))
        reason = f"even at the ends of the error bounds the distance is {low:.3g} > τ = {tolerance:g}"
    elif high <= tolerance and informative >= min_values:
        verdict, pick = "same", int(np.argmax(dmax))
        reason = f"even at the ends of the error bounds the distance is {high:.3g} ≤ τ = {tolerance:g}"
        if ratio is not None:
            proof = ratio.evidence or "a proven eigenvalue ratio"
            reason = f"{proof}: the distance is at most {high:.3g} ≤ τ = {tolerance:g}"
    else:
        verdict = "undetermined"
        pick = int(np.argmax(np.where(np.isfinite(dmax), dmax - dmin, np.inf)))
        if few:
            reason = (
                f"only {informative} informative values (the same shape needs at least {min_values}): "
                "compare more eigenvalues (-k, -n)"
            )
        elif notes:
            reason = notes[0]
        elif not all(bounded) and ratio is None:
            label, x = next(
                (lb, x) for lb, x, ok in (("the first", a, bounded[0]), ("the second", b, bounded[1])) if not ok
            )
            reason = (
                f"{label} spectrum {missing_bounds(x)}: no bound says how far its exact eigenvalues are from "
                f"the computed ones, so the distance {distance:.3g} proves neither 'same' nor 'different'"
            )
        else:
            reason = (
                f"the error bounds are too wide: the distance is between {low:.3g} and {high:.3g}, "
                f"on both sides of τ = {tolerance:g}"
            )
    decidable = verdict == "undetermined" and all(bounded) and not few
    resolution = _resolution(a, b, ga, gb, tolerance) if decidable else None
    worst = {
        "index": pick + 1,
        "eigenvalues": [float(ga.eigenvalues[pick]), float(gb.eigenvalues[pick])],
        "errors": [float(ga.errors[pick]), float(gb.errors[pick])],
        "log_difference": float(ga.value[pick] - gb.value[pick]),
    }
    return Decision(
        verdict,
        n,
        normalization,
        float(tolerance),
        distance,
        low,
        high,
        worst,
        reason,
        resolution,
        bounded,
        notes,
        ratio.evidence if ratio is not None else None,
        tuple(_kappa(x, safety) for x in (a, b)),
    )


def _kappa(spectrum: Spectrum, safety: float | None) -> float:
    """κ of one spectrum's bounds in :func:`decide` (1 for exact values)."""
    if spectrum.exact:
        return 1.0
    return safety if safety is not None else safety_factor(spectrum.degree, smooth_geometry(spectrum))


def _resolution(a: Spectrum, b: Spectrum, ga: LogBounds, gb: LogBounds, tolerance: float) -> dict | None:
    """What would decide an undetermined pair: the budget factor, and the mesh size or degree that gives it."""
    centre = _spread(ga, gb, 0.0)[0]
    gap = _rms(centre)
    if abs(gap - tolerance) <= 1e-3 * tolerance:
        return None  # the best estimate sits on τ itself: no resolution decides
    target_same = gap < tolerance

    def decided(rho: float) -> bool:
        dmin, dmax = _spread(ga, gb, rho)
        return _rms(dmax) <= tolerance if target_same else _rms(dmin) > tolerance

    lo, hi = 0.0, 1.0  # decided(lo) holds (the centres), decided(hi) does not
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if decided(mid) else (lo, mid)
    rho = max(lo, 1e-12)
    out: dict = {"budget_factor": rho, "toward": "same" if target_same else "different"}
    degrees = [s.degree for s in (a, b) if s.degree is not None]
    if not degrees:
        return out
    p = max(degrees)
    dim = a.dim
    out["mesh_size_factor"] = rho ** (1.0 / (2 * p))
    out["dof_factor"] = rho ** (-dim / (2.0 * p))
    rel = max(float(np.max(g.errors / g.eigenvalues)) for g in (ga, gb))
    degree = None
    top = 8 if all(smooth_geometry(s) for s in (a, b)) else MAX_BOUNDED_DEGREE  # degrees whose estimates bound
    if 0 < rel < 1:
        for q in range(p + 1, top + 1):  # predicted relative error at degree q: rel^(q/p) against rel·rho
            if rel ** (q / p) <= rel * rho:
                degree = q
                break
    out["degree"] = degree
    return out
