"""Decisions "same shape or not" with a threshold calibrated from the numerical error of both spectra.

Two uses (section 3 of the seed paper):

:func:`verify`
    quality assessment of a conversion (NURBS → mesh, remeshing, a file-format
    round trip): per-eigenvalue differences of the original and the converted
    shape against an error budget.
:func:`identify`
    identification of copies (copyright): is a suspect shape a copy of a
    stored one, whatever its position, size, mesh or parametrization?

The error budget
----------------
A spectrum computed with ``estimate_errors=True`` carries ``e_i = λ_i(P_p) −
λ_i(P_{p+1})`` on the same cells.  The finite element spaces are nested, so by
the min–max principle ``λ(P_p) ≥ λ(P_{p+1}) ≥ λ`` (the exact eigenvalue of the
discretized geometry) and ``e_i`` is the error of ``λ_i(P_p)`` up to a factor
``1 + O(h²)``.  The fingerprint's budget is how far it moves when the
eigenvalues move to their estimated exact values, with a safety factor
``κ`` (:data:`SAFETY`)::

    b = |f(λ − κ e) − f(λ)| + ε |f(λ)|          (ε = :data:`ROUNDOFF`)

Two fingerprints agree within their numerical error when ``|f_a − f_b| ≤ b_a +
b_b`` value by value (:func:`verify`), or in aggregate when the Euclidean
distance is at most ``‖b_a + b_b‖₂`` (:func:`identify`).  For a triangle mesh
that stands for a smooth surface the budget covers the discretization of the
operator on that mesh, not the polyhedral approximation of the surface: with
P1 elements the former dominates (on icospheres ×7), with P2/P3 on meshes it
does not, which the result notes say.  ``tolerance`` adds an allowance for
shape changes the user accepts (relative to each value).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import numpy as np

from .fingerprint import fingerprint
from .solve import Spectrum

__all__ = ["ROUNDOFF", "SAFETY", "Identification", "Verification", "fingerprint_budget", "identify", "verify"]

logger = logging.getLogger(__name__)

#: Factor on the estimated eigenvalue errors (covers the error of the estimate itself).
SAFETY = 2.0
#: Relative floor of every budget: the eigensolver's accuracy and round-off.
ROUNDOFF = 1e-9


def fingerprint_budget(
    spectrum: Spectrum,
    *,
    normalization: str = "first",
    n: int | None = None,
    reweight: bool = False,
    safety: float = SAFETY,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The fingerprint values of ``spectrum`` and their error budget (``None`` without error estimates)."""
    values = fingerprint(spectrum, normalization=normalization, n=n, reweight=reweight).values
    if spectrum.errors is None:
        return values, None
    lam = np.maximum(spectrum.eigenvalues - safety * spectrum.errors, 0.0)
    moved = fingerprint(
        dataclasses.replace(spectrum, eigenvalues=lam), normalization=normalization, n=n, reweight=reweight
    )
    return values, np.abs(moved.values - values) + ROUNDOFF * np.abs(values)


#: Built-in shapes that are polyhedral approximations of curved ones.
POLYHEDRAL_SHAPES = ("icosphere", "torus-mesh", "polygon-disk")


def _mesh_note(spectrum: Spectrum, label: str) -> list[str]:
    """A note when the budget leaves out a polyhedral approximation error that matters (P2+ on a mesh)."""
    from .geometry.io import SHAPE_FILE_SUFFIXES

    src = spectrum.source.lower()
    mesh_file = any(src.endswith(x) for x in SHAPE_FILE_SUFFIXES if x not in (".json", ".3dm"))
    polyhedral = mesh_file or src.split(":", 1)[0] in POLYHEDRAL_SHAPES
    if spectrum.degree >= 2 and spectrum.dim == 2 and polyhedral:
        return [
            f"{label} is a triangle mesh with P{spectrum.degree}: the budget does not cover how the polyhedron "
            "approximates a smooth surface (use P1, where the discretization error dominates, or --tolerance)"
        ]
    return []


@dataclass(frozen=True)
class Verification:
    """Result of :func:`verify`: per-value differences against the budget, and the verdict.

    Attributes
    ----------
    preserved : bool
        Every value within its budget (+ tolerance).
    values_original, values_converted : (n,) arrays
        The two fingerprints (``normalization="none"``: the eigenvalues).
    relative_difference : (n,) array
        ``|f_c − f_o| / |f_o|``.
    relative_budget : (n,) array
        ``(b_o + b_c) / |f_o| + tolerance``.
    """

    preserved: bool
    normalization: str
    n: int
    tolerance: float
    values_original: np.ndarray
    values_converted: np.ndarray
    relative_difference: np.ndarray
    relative_budget: np.ndarray
    notes: tuple[str, ...] = ()

    @property
    def failing(self) -> np.ndarray:
        """1-based indices of the values outside their budget."""
        return np.flatnonzero(self.relative_difference > self.relative_budget) + 1

    def to_dict(self) -> dict:
        """JSON-ready data."""
        return {
            "verdict": "preserved" if self.preserved else "changed",
            "preserved": self.preserved,
            "normalization": self.normalization,
            "n": self.n,
            "tolerance": self.tolerance,
            "safety_factor": SAFETY,
            "failing": self.failing.tolist(),
            "max_ratio": float(np.max(self.relative_difference / self.relative_budget)),
            "values": [
                {
                    "i": i + 1,
                    "original": float(o),
                    "converted": float(c),
                    "relative_difference": float(r),
                    "relative_budget": float(b),
                    "ok": bool(r <= b),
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
            "notes": list(self.notes),
        }


def verify(
    original: Spectrum,
    converted: Spectrum,
    *,
    normalization: str = "none",
    n: int | None = None,
    tolerance: float = 0.0,
) -> Verification:
    """Whether ``converted`` has the spectrum of ``original`` within the numerical error of both.

    Parameters
    ----------
    original, converted : Spectrum
        Both with error estimates (``compute_spectrum(..., estimate_errors=True)``).
    normalization : str
        ``"none"`` (default) compares the eigenvalues themselves, so a change of
        size or units counts as a change; ``"first"`` etc. ignore the size.
    n : int, optional
        Values compared (default: all non-zero eigenvalues both have).
    tolerance : float
        Relative change of each value that is accepted on top of the numerical budget.

    Raises
    ------
    ValueError
        A spectrum without error estimates, or spectra of different problems
        (boundary condition, dimension).
    """
    for label, s in (("original", original), ("converted", converted)):
        if s.errors is None:
            raise ValueError(
                f"the {label} spectrum has no error estimates; compute it with estimate_errors=True "
                "(CLI: --estimate-errors)"
            )
    if (original.boundary, original.dim) != (converted.boundary, converted.dim):
        raise ValueError(
            f"cannot compare a {original.boundary} problem in {original.dim}-D with a "
            f"{converted.boundary} one in {converted.dim}-D"
        )
    if tolerance < 0:
        raise ValueError(f"tolerance must be ≥ 0, got {tolerance}")
    n = n or min(original.n_nonzero, converted.n_nonzero)
    fo, bo = fingerprint_budget(original, normalization=normalization, n=n)
    fc, bc = fingerprint_budget(converted, normalization=normalization, n=n)
    rel = np.abs(fc - fo) / np.abs(fo)
    budget = (bo + bc) / np.abs(fo) + tolerance
    notes = _mesh_note(original, "the original") + _mesh_note(converted, "the converted shape")
    return Verification(
        preserved=bool(np.all(rel <= budget)),
        normalization=normalization,
        n=n,
        tolerance=tolerance,
        values_original=fo,
        values_converted=fc,
        relative_difference=rel,
        relative_budget=budget,
        notes=tuple(notes),
    )


@dataclass(frozen=True)
class Candidate:
    """A stored shape ranked for a suspect: its distance and the threshold calibrated for the pair."""

    id: int
    name: str
    source: str
    distance: float
    threshold: float
    within: bool
    stored_budget: bool

    def to_dict(self) -> dict:
        """JSON-ready data."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`.

    Attributes
    ----------
    verdict : {"copy", "ambiguous", "no copy"}
        ``"copy"``: the nearest stored shape is within its threshold and no
        other one is; ``"ambiguous"``: several are (the numerical error is
        larger than the differences between them — refine the mesh or raise
        the degree; or the store holds the shape twice); ``"no copy"``: none is.
    match : Candidate or None
        The nearest stored shape when the verdict is ``"copy"``.
    candidates : list of Candidate
        The nearest stored shapes, nearest first (``candidates[1]`` is the runner-up).
    """

    verdict: str

    match: Candidate | None
    candidates: list[Candidate]
    normalization: str
    n: int
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def runner_up(self) -> Candidate | None:
        """The second-nearest stored shape."""
        return self.candidates[1] if len(self.candidates) > 1 else None

    def to_dict(self) -> dict:
        """JSON-ready data: the verdict and its evidence."""
        return {
            "verdict": self.verdict,
            "match": self.match.to_dict() if self.match else None,
            "runner_up": self.runner_up.to_dict() if self.runner_up else None,
            "candidates": [c.to_dict() for c in self.candidates],
            "normalization": self.normalization,
            "n": self.n,
            "distance": "euclidean",
            "threshold_rule": (
                f"distance ≤ ‖b_suspect + b_stored‖₂, b = |f(λ − κe) − f(λ)| + {ROUNDOFF:g}|f|, κ = {SAFETY:g}, "
                "e = λ(P_p) − λ(P_p+1) on the same cells"
            ),
            "notes": list(self.notes),
        }


def identify(
    suspect: Spectrum,
    store,
    *,
    normalization: str = "first",
    n: int | None = None,
    top: int = 5,
    tolerance: float = 0.0,
) -> Identification:
    """Whether ``suspect`` is a copy of a shape in ``store`` (a :class:`shapedna.store.Store`).

    The ``top`` nearest stored shapes (Euclidean distance of the fingerprints)
    each get a threshold ``‖b_suspect + b_stored‖₂`` from the two error budgets
    (plus ``tolerance`` relative to each value); the nearest one is a match
    when its distance is within it.  A stored spectrum without error estimates
    is given the suspect's budget, and a note says so.

    Raises
    ------
    ValueError
        The suspect has no error estimates.
    """
    if suspect.errors is None:
        raise ValueError(
            "the suspect's spectrum has no error estimates; compute it with estimate_errors=True "
            "(CLI: --estimate-errors is implied by `shapedna identify`)"
        )
    n = n or min(suspect.n_nonzero, store.min_nonzero_count(suspect.problem))
    if n < 1:
        raise ValueError(
            f"the store holds no {suspect.dim}-D spectrum of the same kind as the suspect's "
            f"({'Dirichlet' if suspect.problem[1] else 'Neumann/closed'}) "
            "to compare with; add some with `shapedna db add`"
        )
    hits = store.query(suspect, top=top, normalization=normalization, n=n)
    _, bq = fingerprint_budget(suspect, normalization=normalization, n=n)
    notes = _mesh_note(suspect, "the suspect")
    candidates = []
    for d, row in hits:
        fs, bs = fingerprint_budget(row.spectrum, normalization=normalization, n=n)
        own = bs is not None
        if not own:
            bs = bq
        threshold = float(np.linalg.norm(bq + bs + tolerance * np.abs(fs)))
        candidates.append(Candidate(row.id, row.name, row.spectrum.source, d, threshold, d <= threshold, own))
    if candidates and not candidates[0].stored_budget:
        notes.append(f"#{candidates[0].id} was stored without error estimates; the suspect's budget stands in")
    within = [c for c in candidates if c.within]
    if len(within) > 1:
        notes.append(
            "several stored shapes are within their thresholds ("
            + ", ".join(f"#{c.id}" for c in within)
            + "): the numerical error is larger than their differences; refine the meshes or raise the degree"
        )
    verdict = "no copy" if not within else "copy" if len(within) == 1 and within[0] is candidates[0] else "ambiguous"
    match = candidates[0] if verdict == "copy" else None
    return Identification(verdict, match, candidates, normalization, n, tuple(notes))
