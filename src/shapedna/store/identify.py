"""Identification of copies (copyright): is a suspect shape a copy of a stored one?

The store ranks its shapes by the log-RMS distance of their fingerprints to the
suspect's (each pair on its own common length), and each of the nearest is put
to the same-shape rule of :mod:`shapedna.fingerprint.decision` with the error
bounds of both spectra.  The verdict is

* ``"copy"``: some stored shape is proven the same as the suspect (to τ, whatever
  the exact eigenvalues within the bounds are); the nearest such is the match;
* ``"no copy"``: every stored shape of the suspect's kind that can be compared is
  proven different — the nearest by examination (it goes on while the last one
  examined is not proven different), every other one either excluded at once by its
  error reach (:meth:`~shapedna.store.queries.QueryMixin.unexcluded`: ``T − ρ_a − ρ_b > τ``)
  or examined too.  Rows that cannot be compared at all (zero modes that are not zero,
  non-finite values) are left out with a warning, as in every query;
* ``"undetermined"``: neither — some stored shape can be neither confirmed nor
  excluded with the bounds at hand.  The result says what resolution would
  decide (:attr:`Identification.resolution`).

Rows with the same content hash, or the same source stored at several k or
degrees, are one shape: one candidate, decided on its best-bounded row.  A
stored row without error estimates is neither proven the same nor different by
its spectrum; only a proof from the geometry decides it (``ratios``: a cell-for-cell
map between the suspect's mesh and the stored one, which ``identify`` looks for
when the spectra leave a stored shape undecided).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field

from ..fingerprint.bounds import has_error_bounds, missing_bounds
from ..fingerprint.budget import polyhedral_note
from ..fingerprint.decision import (
    DEFAULT_NORMALIZATION,
    MIN_VALUES,
    ROUNDOFF,
    SAME_SHAPE_TOLERANCE,
    Decision,
    RatioBound,
    decide,
)
from ..solve import Spectrum
from ..solve.spectrum import ProblemKind
from .base import BaseStore
from .rows import StoredShape

__all__ = ["MIN_VALUES", "Candidate", "Identification", "StoredSettings", "identify", "suspect_settings"]

logger = logging.getLogger(__name__)

#: Stored shapes examined at most, however many stay undecided.
_MAX_EXAMINED = 200


@dataclass(frozen=True)
class Candidate:
    """A stored shape ranked for a suspect: its distance, the tolerance, and the rule's decision for the pair.

    ``threshold`` is τ and ``within`` says the rule proved the pair the same shape;
    ``distance_low``/``distance_high`` bound the distance of the exact spectra.
    """

    id: int
    name: str
    source: str
    distance: float
    threshold: float
    within: bool
    stored_budget: bool
    decision: str = "undetermined"
    distance_low: float = 0.0
    distance_high: float | None = None
    n: int = 0
    same_shape_rows: tuple[int, ...] = ()
    worst: dict = field(default_factory=dict)
    reason: str = ""
    mesh_map: str | None = None

    def to_dict(self) -> dict:
        """JSON-ready data."""
        out = dataclasses.asdict(self)
        out["same_shape_rows"] = list(self.same_shape_rows)
        return out


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`.

    Attributes
    ----------
    verdict : {"copy", "no copy", "undetermined"}
        See the module docstring.
    match : Candidate or None
        The stored shape proven the same (verdict ``"copy"``).
    candidates : list of Candidate
        The examined stored shapes, nearest first (one per shape).
    normalization : str
    n : int
        Fingerprint values compared with the deciding candidate (the match, the
        nearest undetermined one, or the nearest).
    tolerance : float
        τ.
    decision : Decision or None
        The rule's decision for the deciding candidate.
    resolution : dict or None
        For "undetermined": what would decide (see :func:`shapedna.fingerprint.decide`).
    undecided : list of Candidate
        The candidates that are neither proven the same nor proven different.
    notes : tuple of str
    """

    verdict: str
    match: Candidate | None
    candidates: list[Candidate]
    normalization: str
    n: int
    tolerance: float = SAME_SHAPE_TOLERANCE
    decision: Decision | None = None
    resolution: dict | None = None
    undecided: list[Candidate] = field(default_factory=list)
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def runner_up(self) -> Candidate | None:
        """The nearest examined shape other than the match (other than the nearest when there is no match)."""
        first = self.match or (self.candidates[0] if self.candidates else None)
        return next((c for c in self.candidates if c is not first), None)

    def to_dict(self) -> dict:
        """JSON-ready data: the verdict and its evidence."""
        return {
            "verdict": self.verdict,
            "match": self.match.to_dict() if self.match else None,
            "runner_up": self.runner_up.to_dict() if self.runner_up else None,
            "candidates": [c.to_dict() for c in self.candidates],
            "normalization": self.normalization,
            "n": self.n,
            "distance": "log-rms",
            "tolerance": self.tolerance,
            "safety_factor": self.decision.largest_safety if self.decision else None,
            "decision": self.decision.to_dict() if self.decision else None,
            "resolution": self.resolution,
            "undecided": [c.id for c in self.undecided],
            "threshold_rule": (
                f"same shape when the RMS log-difference of the normalized eigenvalues is ≤ τ = {self.tolerance:g} "
                f"for every exact spectrum within the bounds [λ − κe, λ − e] (± {ROUNDOFF:g} relative) of both, κ "
                f"by degree and geometry (here {_kappas(self.decision)}); different when > τ for every one; "
                "otherwise undetermined"
            ),
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class StoredSettings:
    """The degree and k most stored spectra of one kind have: ``count`` of the ``total`` of that kind."""

    degree: int
    k: int
    count: int
    total: int


def suspect_settings(store: BaseStore, problem: ProblemKind) -> StoredSettings | None:
    """How to compute a suspect of kind ``problem`` so that it compares with the most stored spectra.

    The commonest (degree, k) among the stored finite-element spectra of that kind (exact ones
    have no degree to copy); ``None`` when the store holds none of that kind.
    """
    settings = store.settings_of(problem)
    if not settings:
        return None
    degree, k, count = settings[0]
    return StoredSettings(degree, k, count, sum(c for _, _, c in settings))


def _kappas(decision: Decision | None) -> str:
    """The two κ of a decision, for the rule's text."""
    if decision is None:
        return "none"
    return " and ".join("none measured" if math.isinf(x) else f"{x:g}" for x in decision.safety)


def _all_different(examined: dict) -> bool:
    """Whether every examined shape is proven different (and there is one): decided on its best row, as below."""
    return bool(examined) and all(
        min(_RANK[x[2].verdict] for x in rows) == _RANK["different"] for rows in examined.values()
    )


def _shape_key(row: StoredShape) -> str:
    """What makes two rows one shape: the content hash (else the source)."""
    return row.spectrum.source_hash or f"source:{row.spectrum.source}"


def _candidate(row: StoredShape, d: float, decision: Decision, rows: tuple[int, ...]) -> Candidate:
    return Candidate(
        id=row.id,
        name=row.name,
        source=row.spectrum.source,
        distance=d,
        threshold=decision.tolerance,
        within=decision.verdict == "same",
        stored_budget=decision.bounded[1],
        decision=decision.verdict,
        distance_low=decision.low,
        distance_high=None if decision.high == float("inf") else decision.high,
        n=decision.n,
        same_shape_rows=rows,
        worst=decision.worst,
        reason=decision.reason,
        mesh_map=decision.mesh_map,
    )


_RANK = {"same": 0, "different": 1, "undetermined": 2}


def identify(
    suspect: Spectrum,
    store: BaseStore,
    *,
    normalization: str = DEFAULT_NORMALIZATION,
    n: int | None = None,
    top: int = 10,
    tolerance: float = SAME_SHAPE_TOLERANCE,
    min_values: int = MIN_VALUES,
    replacements: dict[int, Spectrum] | None = None,
    ratios: dict[int, RatioBound] | None = None,
) -> Identification:
    """Whether ``suspect`` is a copy of a shape in ``store`` (see the module docstring).

    Parameters
    ----------
    suspect : Spectrum
        With error estimates (``compute_spectrum(..., estimate_errors=True)``), or exact (``degree=None``).
    store : BaseStore
    normalization : str
        Fingerprint normalization (default :data:`~shapedna.fingerprint.decision.DEFAULT_NORMALIZATION`).
    n : int, optional
        Values compared (default: all each pair has in common).
    top : int
        Stored shapes examined at least (more while the last one is not proven different).
    tolerance : float
        τ: the distance up to which two shapes are the same.
    min_values : int
        Fewest informative values on which "copy" may be said.
    replacements : dict of int to Spectrum, optional
        Spectra to decide with in place of stored rows (by id): the stored shape
        recomputed finer (``identify --refine``).
    ratios : dict of int to RatioBound, optional
        Proven bounds of the suspect's exact eigenvalues over a stored row's (by id):
        a cell-for-cell map between their meshes (:func:`shapedna.geometry.mesh.correspondence.find_map`),
        which :func:`~shapedna.fingerprint.decide` intersects with the spectral bounds.

    Raises
    ------
    ValueError
        The suspect has no error estimates, or the store holds no spectrum of its kind.
    """
    if not has_error_bounds(suspect):
        raise ValueError(f"the suspect's spectrum {missing_bounds(suspect)}")
    replacements, ratios = replacements or {}, ratios or {}
    examined: dict[str, list[tuple[float, StoredShape, Decision]]] = {}
    order: list[str] = []

    def examine(d: float, row: StoredShape) -> None:
        spectrum = replacements.get(row.id, row.spectrum)
        try:
            decision = decide(
                suspect,
                spectrum,
                normalization=normalization,
                n=n,
                tolerance=tolerance,
                min_values=min_values,
                ratio=ratios.get(row.id),
            )
        except ValueError as err:  # one bad row: a warning, the rest answer
            logger.warning("stored shape #%d (%s) cannot be compared: %s; skipped", row.id, row.name, err)
            return
        key = _shape_key(row)
        if key not in examined:
            examined[key] = []
            order.append(key)
        examined[key].append((decision.distance if math.isnan(d) else d, row, decision))

    want = max(top, 1)
    while True:
        hits = store.query(suspect, top=want, normalization=normalization, n=n)
        if not hits:
            raise ValueError(
                f"the store holds no {suspect.dim}-D spectrum of the same kind as the suspect's "
                f"({'Dirichlet' if suspect.problem[1] else 'Neumann/closed'}) "
                "to compare with; add some with `shapedna db add`"
            )
        seen = {r.id for rows in examined.values() for _, r, _ in rows}
        for d, row in hits:
            if row.id not in seen:
                examine(d, row)
        last = examined[order[-1]] if order else []
        exhausted = len(hits) < want
        if exhausted or want >= _MAX_EXAMINED or (last and all(x[2].verdict == "different" for x in last)):
            break
        want = min(2 * want, _MAX_EXAMINED)
    notes: list[str] = []
    if not exhausted and _all_different(examined):  # "no copy" also for the rows not examined: exclude or decide them
        seen = {r.id for rows in examined.values() for _, r, _ in rows}
        rest = [int(i) for i in store.unexcluded(suspect, normalization=normalization, n=n, tolerance=tolerance)]
        rest = [i for i in rest if i not in seen]
        for at in range(0, len(rest), 50):
            for row in store.get_many(rest[at : at + 50]):
                examine(math.nan, row)
            if at + 50 >= _MAX_EXAMINED and not _all_different(examined):
                break
        if rest:
            notes.append(
                f"{len(rest)} stored shape(s) beyond the nearest could not be excluded by their error bounds at "
                "once and were put to the rule one by one"
            )
    candidates = []
    for key in order:
        rows = examined[key]
        d, row, decision = min(rows, key=lambda x: (_RANK[x[2].verdict], x[2].high, x[0], x[1].id))
        ids = tuple(r.id for _, r, _ in rows)
        # the rule's own distance: the ranking's for stored rows, that of the recomputed spectrum for a replacement
        candidates.append((decision, _candidate(row, decision.distance, decision, ids)))
    candidates.sort(key=lambda x: (x[1].distance, x[1].id))
    same = [(dec, c) for dec, c in candidates if dec.verdict == "same"]
    undecided = [(dec, c) for dec, c in candidates if dec.verdict == "undetermined"]
    if same:
        verdict, (decision, match) = "copy", same[0]
    elif undecided:
        verdict, (decision, match) = "undetermined", undecided[0]
    else:
        verdict, (decision, match) = "no copy", candidates[0] if candidates else (None, None)
    notes[:0] = polyhedral_note(suspect, "the suspect")
    if not all(dec.bounded[1] for dec, _ in undecided):
        missing = [c for dec, c in undecided if not dec.bounded[1]]
        notes.append(
            "stored without error estimates (so neither proven the same nor different): "
            + ", ".join(f"#{c.id}" for c in missing)
            + "; store them with estimates (`shapedna db add` does by default) or use `identify --refine`"
        )
    if len(same) > 1:
        notes.append(
            "several stored shapes are proven the same as the suspect to τ ("
            + ", ".join(f"#{c.id}" for _, c in same)
            + "): the store holds shapes within 2τ of each other"
        )
    resolution = decision.resolution if verdict == "undetermined" and decision is not None else None
    return Identification(
        verdict=verdict,
        match=match if verdict == "copy" else None,
        candidates=[c for _, c in candidates],
        normalization=normalization,
        n=decision.n if decision else 0,
        tolerance=tolerance,
        decision=decision,
        resolution=resolution,
        undecided=[c for _, c in undecided],
        notes=tuple(notes),
    )
