"""Every distance between two fingerprints, and the same-shape rule's verdict on them: ``compare_spectra``.

The verdict is the rule's (:mod:`shapedna.fingerprint.decision`) with τ =
:data:`~shapedna.fingerprint.decision.SAME_SHAPE_TOLERANCE` (1 %): "same shape",
"different shapes", or "undetermined" — also whenever a spectrum has no error
bounds, since no threshold on computed values proves a verdict.  The distances
(:data:`~shapedna.fingerprint.distance.DISTANCES`) are reported whatever the verdict.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..solve import Spectrum
from .bounds import has_error_bounds, missing_bounds
from .decision import (
    DECIDABLE_NORMALIZATIONS,
    DEFAULT_NORMALIZATION,
    SAME_SHAPE_TOLERANCE,
    Decision,
    RatioBound,
    compared_length,
    decide,
)
from .distance import DISTANCES, distance
from .normalize import fingerprint

__all__ = ["Comparison", "compare_spectra"]


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare_spectra`: every distance, and the same-shape rule's verdict.

    Attributes
    ----------
    n : int
        Fingerprint values compared.
    normalization : str
    distances : dict of str to float
        The distance of the two fingerprints by each method of :data:`DISTANCES`.
    mean_relative_difference : float
        Mean of ``|f_a − f_b| / |f_b|`` over the computed values (a statistic, not a verdict).
    tolerance : float
        τ of the rule (RMS relative difference up to which the shapes are the same).
    rule : Decision or None
        The same-shape rule's decision, when it applies: both spectra with error
        bounds (estimates, or exact eigenvalues) or a mesh map, a normalization
        of :data:`~shapedna.fingerprint.bounds.DECIDABLE_NORMALIZATIONS` without
        reweighting, one kind of problem.
    reason : str
        Why the verdict is what it is: the rule's reason, or why the rule could
        not be applied (then the verdict is "undetermined").
    """

    n: int
    normalization: str
    distances: dict[str, float]
    mean_relative_difference: float
    tolerance: float
    rule: Decision | None
    reason: str

    @property
    def verdict(self) -> str:
        """``"same shape"``, ``"different shapes"`` or ``"undetermined"``: the rule's verdict, never a threshold's."""
        if self.rule is None:
            return "undetermined"
        return {"same": "same shape", "different": "different shapes"}.get(self.rule.verdict, "undetermined")

    @property
    def same(self) -> bool:
        """Whether the rule proved the two shapes the same."""
        return self.verdict == "same shape"

    def to_dict(self) -> dict:
        """JSON-ready data (the ``shapedna compare --json`` fields after ``a`` and ``b``)."""
        return {
            "n": self.n,
            "normalization": self.normalization,
            "distances": dict(self.distances),
            "mean_relative_difference": self.mean_relative_difference,
            "tolerance": self.tolerance,
            "verdict": self.verdict,
            "reason": self.reason,
            "rule": self.rule.to_dict() if self.rule else None,
        }


def compare_spectra(
    a: Spectrum,
    b: Spectrum,
    *,
    normalization: str = DEFAULT_NORMALIZATION,
    n: int | None = None,
    reweight: bool = False,
    tolerance: float = SAME_SHAPE_TOLERANCE,
    ratio: RatioBound | None = None,
) -> Comparison:
    """Fingerprint ``a`` and ``b`` alike, measure every distance, and put them to the same-shape rule.

    The verdict is the rule's (:func:`~shapedna.fingerprint.decide`): "same shape"
    only when the error bounds (or a mesh map) prove the normalized spectra within
    τ, "different shapes" only when they prove them apart by more, otherwise — and
    whenever the rule cannot be applied (a spectrum without error estimates, a
    reweighted or other normalization, two kinds of problem) — "undetermined",
    with the reason.  The distances are reported whatever the verdict.

    Parameters
    ----------
    a, b : Spectrum
        Computed with error estimates (``compute_spectrum(..., estimate_errors=True)``)
        for a verdict, or exact.
    normalization, reweight
        As for :func:`shapedna.fingerprint.fingerprint`.
    n : int, optional
        Values compared (default: all non-zero eigenvalues both have).
    tolerance : float
        τ: RMS relative difference of the normalized eigenvalues up to which the
        shapes are the same (default :data:`SAME_SHAPE_TOLERANCE`, 1 %).
    ratio : RatioBound, optional
        Proven bounds of ``Λ_i(a)/Λ_i(b)`` (a mesh map) for the rule's verdict.

    Raises
    ------
    ValueError
        ``tolerance`` negative.
    """
    if not tolerance >= 0:
        raise ValueError(f"tolerance must be ≥ 0, got {tolerance}")
    n = compared_length(a.n_nonzero, b.n_nonzero, n=n)
    fa = fingerprint(a, normalization=normalization, n=n, reweight=reweight)
    fb = fingerprint(b, normalization=normalization, n=n, reweight=reweight)
    mean_rel = float(np.mean(np.abs(fa.values - fb.values) / np.abs(fb.values)))
    why_not = _why_no_rule(a, b, normalization, reweight, ratio)
    rule = None
    if why_not is None:
        rule = decide(a, b, normalization=normalization, n=n, tolerance=tolerance, ratio=ratio)
    return Comparison(
        n=n,
        normalization=normalization,
        distances={m: distance(fa, fb, method=m) for m in DISTANCES},
        mean_relative_difference=mean_rel,
        tolerance=tolerance,
        rule=rule,
        reason=rule.reason if rule is not None else why_not,
    )


def _why_no_rule(a: Spectrum, b: Spectrum, normalization: str, reweight: bool, ratio: RatioBound | None) -> str | None:
    """Why the same-shape rule cannot decide this pair (``None`` when it can)."""
    if a.problem != b.problem:
        return f"the spectra are of two kinds of problem ({_kind(a)} and {_kind(b)}): only distances, no verdict"
    if reweight or normalization not in DECIDABLE_NORMALIZATIONS:
        how = "reweighted values" if reweight else f"the {normalization!r} normalization"
        return (
            f"the rule bounds the fingerprints of the normalizations {', '.join(DECIDABLE_NORMALIZATIONS)} "
            f"without reweighting, not {how}: only distances, no verdict"
        )
    missing = [(label, x) for label, x in (("A", a), ("B", b)) if not has_error_bounds(x)]
    if missing and ratio is None:
        if all(x.degree is not None and x.errors is None for _, x in missing):
            which = " and ".join(label for label, _ in missing)
            return (
                f"{which} {'has' if len(missing) == 1 else 'have'} no error estimates, so no bound says how far "
                "the computed eigenvalues are from the exact ones and no difference of them proves anything: "
                "compute with error estimates (shapedna compare does unless --no-estimate-errors; "
                "compute_spectrum(..., estimate_errors=True)) or give spectrum files written with them"
            )
        label, x = next((label, x) for label, x in missing if x.degree is None or x.errors is not None)
        return f"{label} {missing_bounds(x)}; no difference of its values proves anything"
    return None


def _kind(s: Spectrum) -> str:
    """The problem's kind in words (for a reason)."""
    where = "surface" if s.dim == 2 else "solid"
    return f"a Dirichlet {where} problem" if s.problem.dirichlet else f"a {where} problem with zero modes"
