"""Same shape or not, for conversions and plain pairs: ``verify``, ``compare_spectra`` and the error budget.

Both go through the one same-shape rule of :mod:`shapedna.fingerprint.decision`
(identification of copies in a store, :func:`shapedna.store.identify`, does too):

:func:`verify`
    quality assessment of a conversion (NURBS → mesh, remeshing, a file-format
    round trip): "preserved" only when the rule proves the two spectra the same
    to τ = :data:`~shapedna.fingerprint.decision.PRESERVED_TOLERANCE` (0.1 %;
    normalization ``"none"`` by default, so a change of size is a change — and
    the result says when all values differ by one factor, a uniform scale),
    "changed" when it proves them different, otherwise "undetermined".
:func:`compare_spectra`
    every distance between two fingerprints, and the rule's verdict with τ =
    :data:`~shapedna.fingerprint.decision.SAME_SHAPE_TOLERANCE` (1 %): "same
    shape", "different shapes", or "undetermined" — also whenever a spectrum
    has no error estimates, since no threshold on computed values proves a
    verdict.

:func:`fingerprint_budget` gives the symmetric per-value budget
``b = |f(λ − κe) − f(λ)| + ε|f(λ)|`` that older code and plots use; the rule
itself uses the one-sided bounds ``[λ − κe, λ − e]``.  For a triangle mesh that
stands for a smooth surface the bounds cover the discretization of the operator
on that mesh, not the polyhedral approximation of the surface, which the result
notes say (:func:`polyhedral_note`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..geometry.catalog import POLYHEDRAL_SHAPES
from ..geometry.io import CAD_SUFFIXES, SHAPE_FILE_SUFFIXES
from ..solve import Spectrum
from .bounds import has_error_bounds, missing_bounds
from .decision import (
    DECIDABLE_NORMALIZATIONS,
    DEFAULT_NORMALIZATION,
    PRESERVED_TOLERANCE,
    ROUNDOFF,
    SAFETY,
    SAME_SHAPE_TOLERANCE,
    Decision,
    RatioBound,
    compared_length,
    decide,
    log_bounds,
)
from .distance import DISTANCES, distance
from .normalize import fingerprint

__all__ = [
    "POLYHEDRAL_SHAPES",
    "PRESERVED_TOLERANCE",
    "ROUNDOFF",
    "SAFETY",
    "SAME_SHAPE_TOLERANCE",
    "Comparison",
    "Verification",
    "compare_spectra",
    "fingerprint_budget",
    "is_polyhedral_source",
    "polyhedral_note",
    "verify",
]


def fingerprint_budget(
    spectrum: Spectrum,
    *,
    normalization: str = "first",
    n: int | None = None,
    reweight: bool = False,
    safety: float = SAFETY,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The fingerprint values of ``spectrum`` and their error budget.

    Returns
    -------
    values : (n,) array
        As :func:`shapedna.fingerprint.fingerprint` gives them.
    budget : (n,) array or None
        ``|f(λ − κe) − f(λ)| + ε|f(λ)|`` (see the module docstring); ``None``
        when the spectrum has no error estimates.
    """
    values = fingerprint(spectrum, normalization=normalization, n=n, reweight=reweight).values
    if spectrum.errors is None:
        return values, None
    lam = np.maximum(spectrum.eigenvalues - safety * spectrum.errors, 0.0)
    moved = fingerprint(
        dataclasses.replace(spectrum, eigenvalues=lam), normalization=normalization, n=n, reweight=reweight
    )
    return values, np.abs(moved.values - values) + ROUNDOFF * np.abs(values)


def is_polyhedral_source(source: str) -> bool:
    """Whether ``source`` names a polyhedral surface: a mesh file or a built-in of :data:`POLYHEDRAL_SHAPES`.

    A guess from the source string (path or shape spec) alone; NURBS ``.json``
    and ``.3dm`` files and CAD models are exact surfaces.
    """
    src = source.lower()
    mesh_file = any(src.endswith(x) for x in SHAPE_FILE_SUFFIXES if x not in (".json", ".3dm", *CAD_SUFFIXES))
    return mesh_file or src.split(":", 1)[0] in POLYHEDRAL_SHAPES


def polyhedral_note(spectrum: Spectrum, label: str) -> list[str]:
    """A note when the budget leaves out a polyhedral approximation error that matters (P2+ on a mesh).

    Parameters
    ----------
    spectrum : Spectrum
    label : str
        How the note names the shape (``"the suspect"``, ``"the original"``).

    Returns
    -------
    list of str
        One note, or none.
    """
    polyhedral = spectrum.polyhedral
    if polyhedral is None:  # not recorded (an older file or store row): told from the source
        polyhedral = is_polyhedral_source(spectrum.source)
    if (spectrum.degree or 0) >= 2 and spectrum.dim == 2 and polyhedral:
        return [
            f"{label} is a triangle mesh with P{spectrum.degree}: the budget does not cover how the polyhedron "
            "approximates a smooth surface (use P1, where the discretization error dominates, or --tolerance)"
        ]
    return []


@dataclass(frozen=True)
class Verification:
    """Result of :func:`verify`: per-value differences, the rule's decision, and the verdict.

    Attributes
    ----------
    preserved : bool
        The rule proved the spectra the same to the tolerance.
    normalization : str
    n : int
        Values compared.
    tolerance : float
        τ of the rule.
    values_original, values_converted : (n,) arrays
        The two fingerprints (``normalization="none"``: the eigenvalues).
    relative_difference : (n,) array
        ``|f_c − f_o| / |f_o|``.
    relative_budget : (n,) array
        Per value, the relative width the error bounds of both allow (``(hi − lo)/2`` of each, summed).
    decision : Decision
        The rule's decision (distance, its bounds, the worst value).
    uniform_scale : float or None
        When the values differ but by one factor (the ``"first"``-normalized
        spectra are the same by the rule): the length scale ``s`` of the
        converted shape against the original (eigenvalues scale like ``1/s²``).
    notes : tuple of str
    """

    preserved: bool
    normalization: str
    n: int
    tolerance: float
    values_original: np.ndarray
    values_converted: np.ndarray
    relative_difference: np.ndarray
    relative_budget: np.ndarray
    decision: Decision | None = None
    uniform_scale: float | None = None
    notes: tuple[str, ...] = ()

    @property
    def verdict(self) -> str:
        """``"preserved"``, ``"changed"`` or ``"undetermined"``."""
        if self.decision is None:
            return "preserved" if self.preserved else "changed"
        return {"same": "preserved", "different": "changed"}.get(self.decision.verdict, "undetermined")

    @property
    def failing(self) -> np.ndarray:
        """1-based indices of the values that alone differ by more than the tolerance, beyond their bounds."""
        return np.flatnonzero(self.relative_difference - self.relative_budget > self.tolerance) + 1

    def to_dict(self) -> dict:
        """JSON-ready data."""
        return {
            "verdict": self.verdict,
            "preserved": self.preserved,
            "normalization": self.normalization,
            "n": self.n,
            "tolerance": self.tolerance,
            "safety_factor": self.decision.largest_safety if self.decision else None,
            "failing": self.failing.tolist(),
            "max_ratio": float(np.max(self.relative_difference / np.maximum(self.relative_budget, 1e-300))),
            "values": [
                {
                    "i": i + 1,
                    "original": float(o),
                    "converted": float(c),
                    "relative_difference": float(r),
                    "relative_budget": float(b),
                    "ok": bool(r - b <= self.tolerance),
                }
                for i, (o, c, r, b) in enumerate(
                    zip(
                        self.values_original,
                        self.values_converted,
                        self.relative_difference,
                        self.relative_budget,
                        strict=True,
                    )
                )
            ],
            "decision": self.decision.to_dict() if self.decision else None,
            "uniform_scale": self.uniform_scale,
            "notes": list(self.notes),
        }


def verify(
    original: Spectrum,
    converted: Spectrum,
    *,
    normalization: str = "none",
    n: int | None = None,
    tolerance: float = PRESERVED_TOLERANCE,
    ignore_units: bool = False,
    ratio: RatioBound | None = None,
) -> Verification:
    """Whether ``converted`` has the spectrum of ``original``: the same-shape rule with τ = ``tolerance``.

    Parameters
    ----------
    original, converted : Spectrum
        Both with error estimates (``compute_spectrum(..., estimate_errors=True)``).
    normalization : str
        ``"none"`` (default) compares the eigenvalues themselves, so a change of
        size or units counts as a change (and the result says when it is one
        uniform scale); ``"first"`` etc. ignore the size.
    n : int, optional
        Values compared (default: all non-zero eigenvalues both have).
    tolerance : float
        τ: the RMS relative change of the values up to which the shape is preserved
        (default :data:`~shapedna.fingerprint.decision.PRESERVED_TOLERANCE`).
    ignore_units : bool
        Compare spectra whose recorded length units (CAD models, ``--unit``) differ.
    ratio : RatioBound, optional
        Proven bounds of ``Λ_i(original)/Λ_i(converted)`` from a cell-for-cell map of
        their meshes (:meth:`RatioBound.between`): a renumbered, moved or
        midpoint-subdivided file is then "preserved" (or, under ``none``, a rescaled
        one "changed") whatever the error estimates.

    Raises
    ------
    ValueError
        A spectrum without error estimates, spectra of different problems
        (boundary condition, dimension), or of different length units (unless ``ignore_units``).
    """
    from ..geometry.cad.units import unit_of_notes  # not at import: the cad package loads its gmsh readers

    units = (unit_of_notes(original.notes), unit_of_notes(converted.notes))
    if None not in units and units[0] != units[1] and not ignore_units:
        raise ValueError(
            f"the spectra are in different length units ({units[0]} and {units[1]}): read both in one unit "
            "(--unit) or compare anyway with --ignore-units"
        )
    for label, s in (("original", original), ("converted", converted)):
        if not has_error_bounds(s):
            raise ValueError(f"the {label} spectrum {missing_bounds(s)}")
    if (original.boundary, original.dim) != (converted.boundary, converted.dim):
        raise ValueError(
            f"cannot compare a {original.boundary} problem in {original.dim}-D with a "
            f"{converted.boundary} one in {converted.dim}-D"
        )
    if tolerance < 0:
        raise ValueError(f"tolerance must be ≥ 0, got {tolerance}")
    decision = decide(original, converted, normalization=normalization, n=n, tolerance=tolerance, ratio=ratio)
    n = decision.n
    fo = fingerprint(original, normalization=normalization, n=n).values
    fc = fingerprint(converted, normalization=normalization, n=n).values
    bo, bc = (log_bounds(x, n, normalization=normalization) for x in (original, converted))
    rel = np.abs(fc - fo) / np.abs(fo)
    budget = (bo.hi - bo.lo) / 2 + (bc.hi - bc.lo) / 2
    notes = polyhedral_note(original, "the original") + polyhedral_note(converted, "the converted shape")
    scale = None
    if decision.verdict != "same" and normalization in ("none", "area") and n >= 2:
        shape_only = decide(original, converted, normalization="first", n=n, tolerance=tolerance, ratio=ratio)
        if shape_only.verdict == "same":
            ratio = float(np.exp(np.mean(np.log(fc / fo))))
            scale = ratio**-0.5
            notes.append(
                f"every value differs by one factor ({ratio:.6g}): the same shape at another size, "
                f"a uniform scale ×{scale:.6g} (compare with --normalization first to ignore the size)"
            )
    if units[0] != units[1]:
        notes.append(
            f"length units: {units[0] or 'unknown'} and {units[1] or 'unknown'}"
            + (" (compared anyway, --ignore-units)" if None not in units else " (one is not recorded: assumed equal)")
        )
    return Verification(
        preserved=decision.verdict == "same",
        normalization=normalization,
        n=n,
        tolerance=tolerance,
        values_original=fo,
        values_converted=fc,
        relative_difference=rel,
        relative_budget=budget,
        decision=decision,
        uniform_scale=scale,
        notes=tuple(notes),
    )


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
        if all(x.degree is not None for _, x in missing):
            which = " and ".join(label for label, _ in missing)
            return (
                f"{which} {'has' if len(missing) == 1 else 'have'} no error estimates, so no bound says how far "
                "the computed eigenvalues are from the exact ones and no difference of them proves anything: "
                "compute with error estimates (shapedna compare does unless --no-estimate-errors; "
                "compute_spectrum(..., estimate_errors=True)) or give spectrum files written with them"
            )
        label, x = next((label, x) for label, x in missing if x.degree is None)
        return f"{label} {missing_bounds(x)}; no difference of its values proves anything"
    return None


def _kind(s: Spectrum) -> str:
    """The problem's kind in words (for a reason)."""
    where = "surface" if s.dim == 2 else "solid"
    return f"a Dirichlet {where} problem" if s.problem.dirichlet else f"a {where} problem with zero modes"
