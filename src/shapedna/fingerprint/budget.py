"""Same shape or not, for conversions: ``verify`` and the error budget (plain pairs: :mod:`.comparison`).

It goes through the one same-shape rule of :mod:`shapedna.fingerprint.decision`
(as ``compare_spectra`` and the identification of copies in a store, :func:`shapedna.store.identify`, do):

:func:`verify`
    quality assessment of a conversion (NURBS → mesh, remeshing, a file-format
    round trip): "preserved" only when the rule proves the two spectra the same
    to τ = :data:`~shapedna.fingerprint.decision.PRESERVED_TOLERANCE` (0.1 %;
    normalization ``"none"`` by default, so a change of size is a change — and
    the result says when all values differ by one factor, a uniform scale),
    "changed" when it proves them different, otherwise "undetermined".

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
    PRESERVED_TOLERANCE,
    ROUNDOFF,
    SAFETY,
    SAME_SHAPE_TOLERANCE,
    Decision,
    RatioBound,
    decide,
    log_bounds,
)
from .normalize import fingerprint

__all__ = [
    "POLYHEDRAL_SHAPES",
    "PRESERVED_TOLERANCE",
    "ROUNDOFF",
    "SAFETY",
    "SAME_SHAPE_TOLERANCE",
    "Verification",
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
