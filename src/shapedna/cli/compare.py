"""``shapedna compare``, ``mds``, ``identify`` and ``verify``: several shapes, distances and verdicts."""

from __future__ import annotations

import argparse
import json

from ..fingerprint import (
    PRESERVED_TOLERANCE,
    SAME_SHAPE_TOLERANCE,
    RatioBound,
    compare_spectra,
    verify,
)
from ..fingerprint.budget import is_polyhedral_source
from ..geometry import load_shape
from ..solve.spectrum import ProblemKind
from ..solve.spectrum_io import read_if_spectrum
from .argument_groups import add_fingerprint_options, add_spectrum_options, estimates_by_default, set_help
from .argument_types import NON_NEGATIVE, SHAPE_COUNT
from .arguments import NEGATIVE_VERDICT, UNDETERMINED_VERDICT
from .inputs import open_store, spectrum_of
from .options import read_options

__all__ = [
    "add_compare_parser",
    "add_identify_parser",
    "add_verify_parser",
    "cmd_compare",
    "cmd_identify",
    "cmd_verify",
]


def add_compare_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna compare`` (error estimates on by default: the verdict needs them)."""
    cp = sub.add_parser(
        "compare",
        help="distances between two shapes and the same-shape rule's verdict",
        description="Fingerprint two shapes (or spectrum JSON files) the same way, compare them under every "
        "distance, and put them to the same-shape rule of identify: same shape when the error bounds prove the "
        "RMS relative difference of the normalized eigenvalues ≤ τ (--tolerance, default "
        f"{SAME_SHAPE_TOLERANCE:g}), different shapes when they prove it > τ, otherwise undetermined — also "
        "when a spectrum has no error estimates (--no-estimate-errors, or a spectrum file without them): no "
        "threshold on computed eigenvalues proves a verdict. A and B may be spectrum files (.json, .ev).",
    )
    cp.add_argument("a", metavar="A")
    cp.add_argument("b", metavar="B")
    add_spectrum_options(cp)
    estimates_by_default(
        cp,
        "also solve with degree p+1 on the same cells: error bounds of every eigenvalue, which the verdict "
        "needs (the default)",
        "no error estimates (half the work): distances only, the verdict is undetermined unless a mesh map decides",
    )
    add_fingerprint_options(cp)
    cp.add_argument(
        "--tolerance",
        type=NON_NEGATIVE,
        default=SAME_SHAPE_TOLERANCE,
        help=f"τ: RMS relative difference of the normalized eigenvalues up to which A and B are the same shape "
        f"(default {SAME_SHAPE_TOLERANCE:g})",
    )
    cp.add_argument("--threshold", action=_Removed, help=argparse.SUPPRESS)
    cp.add_argument(
        "--no-map",
        action="store_true",
        help="do not look for a cell-for-cell map between the two meshes (a moved, renumbered or "
        "subdivided copy, which proves the eigenvalue ratio: see identify)",
    )
    cp.add_argument("--json", action="store_true", help="print the result as JSON")
    cp.set_defaults(func=cmd_compare)


class _Removed(argparse.Action):
    """``compare --threshold``, removed: a usage error that says what replaced it."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        parser.error(
            f"{option_string} was removed: a threshold on computed eigenvalues proved nothing. The verdict now "
            "follows from error bounds (computed by default) with τ = --tolerance (RMS relative difference, "
            f"default {SAME_SHAPE_TOLERANCE:g}); the mean relative difference is still printed"
        )


def add_identify_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna identify`` (error estimates always on)."""
    idf = sub.add_parser(
        "identify",
        help="is SUSPECT a copy of a stored shape? (copy / no copy / undetermined, with evidence)",
        description="Compute the suspect's spectrum with error estimates (degree p and p+1 on the same cells), "
        "rank the stored shapes by the RMS log-difference of their fingerprints and put the nearest to the "
        "same-shape rule: every exact eigenvalue lies in [λ − κe, λ − e] (κ on meshes 2.8, 7, 190, 680 for P1–P4, "
        "none above); "
        "the pair is the same shape when the "
        f"distance is ≤ τ (--tolerance, default {SAME_SHAPE_TOLERANCE:g}) at every end of both bounds, different "
        "when it is > τ at every end. A suspect mesh that is a stored mesh moved, mirrored, scaled, renumbered "
        "or midpoint-subdivided is proven the same by a cell-for-cell map between them, whose distortion bounds "
        "the ratio of the exact eigenvalues (--no-map skips it). "
        "Verdict: copy (a stored shape proven the same), no copy (every examined "
        "one proven different), undetermined (the bounds are too wide: the output says what degree or mesh "
        "would decide; --refine recomputes). Without --degree or -k the suspect is computed like the stored "
        "spectra of its kind (their commonest degree and k), and the output says so.",
    )
    idf.add_argument("input", metavar="SUSPECT", help="shape, mesh file or spectrum file (.json, .ev) with errors")
    add_spectrum_options(idf)
    set_help(
        idf, "degree", "Lagrange element degree p, 1–7 (default: that of the stored spectra of the suspect's kind)"
    )
    set_help(idf, "k", "number of eigenvalues (default: that of the stored spectra of the suspect's kind)")
    add_fingerprint_options(idf)
    idf.add_argument("--db", default="shapedna.sqlite", help="store file (default shapedna.sqlite)")
    idf.add_argument(
        "--top", type=SHAPE_COUNT, default=10, help="stored shapes examined at least (more while undecided; default 10)"
    )
    idf.add_argument(
        "--tolerance",
        type=NON_NEGATIVE,
        default=SAME_SHAPE_TOLERANCE,
        help=f"τ: RMS relative difference of the normalized eigenvalues up to which two shapes are the same "
        f"(default {SAME_SHAPE_TOLERANCE:g})",
    )
    idf.add_argument(
        "--refine",
        action="store_true",
        help="when undetermined: recompute the suspect and the undecided stored shapes (from their sources) at "
        "the degree that would decide, and decide again (nothing is stored)",
    )
    idf.add_argument(
        "--no-map",
        action="store_true",
        help="when undetermined, do not read the undecided stored meshes to look for a cell-for-cell map "
        "onto the suspect's (default: look; a mesh that is a stored one moved, mirrored, scaled, "
        "renumbered or midpoint-subdivided is then a proven copy, its eigenvalue ratio bounded by the "
        "map's distortion)",
    )
    idf.add_argument("--json", action="store_true", help="print the verdict and its evidence as JSON")
    idf.set_defaults(func=cmd_identify, estimate_errors=True, degree=None, k=None)
    set_help(idf, "estimate_errors", "error estimates of the suspect, from degree p+1 (always on: the rule needs them)")


def add_verify_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna verify`` (error estimates always on, -k 30)."""
    vf = sub.add_parser(
        "verify",
        help="did a conversion preserve the shape? (preserved / changed / undetermined)",
        description="Compute both spectra with error estimates (degree p and p+1 on the same cells) and put them "
        "to the same-shape rule of identify with τ = --tolerance: preserved when the RMS relative difference of "
        "the eigenvalues is ≤ τ at every end of both error bounds, changed when it is > τ at every end, otherwise "
        "undetermined. The default normalization 'none' counts a change of size or units as a change (the output "
        "says when all values differ by one factor).",
    )
    vf.add_argument("original", metavar="ORIGINAL")
    vf.add_argument("converted", metavar="CONVERTED")
    add_spectrum_options(vf)
    add_fingerprint_options(vf, default="none")
    vf.add_argument(
        "--tolerance",
        type=NON_NEGATIVE,
        default=PRESERVED_TOLERANCE,
        help=f"τ: RMS relative change of the eigenvalues up to which the shape is preserved "
        f"(default {PRESERVED_TOLERANCE:g})",
    )
    vf.add_argument(
        "--no-map",
        action="store_true",
        help="do not look for a cell-for-cell map between the two meshes (default: look; a renumbered, "
        "moved or subdivided file is then proven preserved by the map)",
    )
    vf.add_argument("--json", action="store_true", help="print the per-eigenvalue table and verdict as JSON")
    vf.add_argument(
        "--ignore-units",
        action="store_true",
        help="compare spectra whose recorded length units differ (CAD models; default: refuse)",
    )
    vf.set_defaults(func=cmd_verify, estimate_errors=True, k=30)
    set_help(vf, "estimate_errors", "error estimates of both, from degree p+1 (always on: the rule needs them)")


def cmd_compare(args: argparse.Namespace) -> int:
    """``shapedna compare``: every distance, and the rule's verdict (exit 0 same, 3 different, 4 undetermined)."""
    sa, sb = spectrum_of(args.a, args), spectrum_of(args.b, args)
    ratio = _ratio_of_files(args.a, args.b, args)
    result = compare_spectra(
        sa,
        sb,
        normalization=args.normalization,
        n=args.n,
        reweight=args.reweight,
        tolerance=args.tolerance,
        ratio=ratio,
    )
    status = _COMPARE_STATUS[result.verdict]
    if args.json:
        print(json.dumps({"a": args.a, "b": args.b, **result.to_dict()}, indent=1))
        return status
    print(f"# {args.a} vs {args.b}: {result.n} values, {args.normalization} normalization")
    for m, d in result.distances.items():
        print(f"{m:>12}  {d:.6g}")
    print(f"mean relative difference {result.mean_relative_difference:.3g} (computed values)")
    r = result.rule
    if r is not None:
        how = "error bounds of both" + (" and the mesh map" if ratio is not None else "")
        high = "∞" if r.high == float("inf") else f"{r.high:.3g}"
        print(f"exact spectra ({how}): RMS log-difference {r.low:.3g}–{high}, τ = {r.tolerance:g}")
    print(f"verdict: {result.verdict} — {result.reason}")
    if r is not None and r.resolution:
        print(_to_decide(r.resolution, "compare --degree {degree}"))
    return status


_COMPARE_STATUS = {"same shape": 0, "different shapes": NEGATIVE_VERDICT, "undetermined": UNDETERMINED_VERDICT}
_STATUS = {"copy": 0, "no copy": NEGATIVE_VERDICT, "undetermined": UNDETERMINED_VERDICT}


def cmd_identify(args: argparse.Namespace) -> int:
    """``shapedna identify``: copy / no copy / undetermined, with the evidence (exit 0 / 3 / 4)."""
    from ..store import identify

    with open_store(args.db, readonly=True) as db:
        spectrum = read_if_spectrum(args.input)  # a spectrum file is compared as it is
        chosen = None if spectrum is not None else _settings_from_store(args, db)
        if spectrum is None:
            spectrum = spectrum_of(args.input, args)
        options = {"normalization": args.normalization, "n": args.n, "top": args.top, "tolerance": args.tolerance}
        result = identify(spectrum, db, **options)
        mapped: list[str] = []
        if result.verdict == "undetermined" and not args.no_map and read_if_spectrum(args.input) is None:
            options["ratios"], mapped = _mesh_maps(args, db, result, spectrum)
            if options["ratios"]:
                result = identify(spectrum, db, **options)
        refined = []
        if args.refine and result.verdict == "undetermined" and result.resolution:
            spectrum, result, refined = _refine(args, db, spectrum, result, options)
    notes = ([chosen] if chosen else []) + mapped + refined + list(result.notes)
    if args.json:
        print(json.dumps({"suspect": args.input, **result.to_dict(), "notes": notes}, indent=1))
        return _STATUS[result.verdict]
    degree = spectrum.element
    print(
        f"# {args.input}: {degree}, {spectrum.n_dofs} DOFs; {result.normalization}, distance = RMS log-difference, "
        f"τ = {result.tolerance:g}"
    )
    print(f"{'rank':>4}  {'id':>6}  {'name':<40} {'distance':>10} {'bounds':>21}  {'n':>4}  decision")
    for rank, c in enumerate(result.candidates, 1):
        high = "∞" if c.distance_high is None else f"{c.distance_high:.3g}"
        bounds = f"{c.distance_low:.3g}–{high}"
        also = f" (rows {', '.join(f'#{i}' for i in c.same_shape_rows)})" if len(c.same_shape_rows) > 1 else ""
        print(
            f"{rank:>4}  #{c.id:<5}  {c.name[:40]:<40} {c.distance:>10.3g} {bounds:>21}  {c.n:>4}  {c.decision}{also}"
        )
    for note in notes:
        print(f"# note: {note}")
    print(_verdict_line(result))
    return _STATUS[result.verdict]


def _verdict_line(result) -> str:
    """The verdict with its evidence: distance, bound, worst eigenvalue, runner-up, and what would decide."""
    dec = result.decision
    r = result.runner_up
    runner = f"; runner-up #{r.id} {r.name} at {r.distance:.3g} ({r.decision})" if r else ""
    if dec is None:
        return f"verdict: {result.verdict}"
    w = dec.worst
    worst = (
        f"worst λ{w['index']}: {w['eigenvalues'][0]:.8g} ± {w['errors'][0]:.2g} against "
        f"{w['eigenvalues'][1]:.8g} ± {w['errors'][1]:.2g}"
    )
    c = result.match if result.match is not None else result.candidates[0]
    high = "∞" if c.distance_high is None else f"{c.distance_high:.3g}"
    if result.verdict == "copy" and c.mesh_map:
        return (
            f"verdict: copy of #{c.id} {c.name} (proven by the mesh map: the exact spectra are at most {high} "
            f"apart ≤ τ {dec.tolerance:g}; the computed ones {c.distance:.3g}, their discretization errors{runner})"
        )
    if result.verdict == "copy":
        return (
            f"verdict: copy of #{c.id} {c.name} (distance {c.distance:.3g}, at most {high} ≤ τ {dec.tolerance:g}; "
            f"{worst}{runner})"
        )
    if result.verdict == "no copy":
        return (
            f"verdict: no copy (nearest #{c.id} {c.name} at {c.distance:.3g}, at least {c.distance_low:.3g} > τ "
            f"{dec.tolerance:g}; {worst}{runner})"
        )
    u = result.undecided[0]
    line = f"verdict: undetermined (#{u.id} {u.name}: {u.reason}; {worst}{runner})"
    if result.resolution:
        line += "\n" + _to_decide(result.resolution, "identify --degree {degree}, or --refine")
    return line


def _to_decide(res: dict, how: str) -> str:
    """The ``# to decide:`` line of an undetermined pair: what error bounds, degree or mesh would decide."""
    todo = [f"error bounds ×{res['budget_factor']:.2g}"]
    if res.get("degree"):
        todo.append(f"degree {res['degree']} ({how.format(degree=res['degree'])})")
    if res.get("mesh_size_factor"):
        todo.append(f"or a mesh {1 / res['mesh_size_factor']:.2g}× finer ({res['dof_factor']:.2g}× the DOFs)")
    return "# to decide: " + ", ".join(todo)


def _refine(args, db, suspect, result, options):
    """``identify --refine``: the suspect and the undecided stored shapes recomputed finer until the rule decides.

    The steps are :func:`~shapedna.fingerprint.refinement_steps`: one degree up, then that
    degree on midpoint-subdivided meshes (the same polyhedral surfaces).  Nothing is stored.
    """
    from ..compute import compute_spectrum
    from ..fingerprint import refinement_steps
    from ..fingerprint.reliability import smooth_geometry
    from ..geometry import TriangleMesh
    from ..store import identify
    from ..store.mesh_maps import load_stored

    if suspect.degree is None or read_if_spectrum(args.input) is not None:
        return suspect, result, []
    k = len(suspect.eigenvalues)
    loaded = _suspect_shape(args)
    if suspect.source_hash and loaded.content_hash() != suspect.source_hash:
        return suspect, result, [f"--refine: {args.input} changed while it was read: not recomputed"]
    rows = {c.id: db.get(c.id) for c in result.undecided}
    stored, done = {}, []
    for i, row in rows.items():
        try:
            stored[i] = load_stored(row)
        except (ValueError, OSError) as err:
            done.append(f"--refine: #{i} {row.name} could not be read from {row.spectrum.source!r}: {err}")
    meshes = all(isinstance(x, TriangleMesh) for x in [loaded, *stored.values()])
    n_dofs = max([suspect.n_dofs] + [row.spectrum.n_dofs or 0 for row in rows.values()])
    smooth = all(smooth_geometry(s) for s in [suspect, *(row.spectrum for row in rows.values())])
    predicted = (result.resolution or {}).get("degree")
    for degree, levels in refinement_steps(
        suspect.degree, n_dofs, dim=suspect.dim, subdividable=meshes, predicted=predicted, smooth=smooth
    ):
        args.degree = degree
        suspect = spectrum_of(loaded.subdivided(levels) if levels else loaded, args)
        replacements = {}
        for c in result.undecided:
            if c.id not in stored:
                continue
            row = rows[c.id]
            try:
                shape = stored[c.id].subdivided(levels) if levels else stored[c.id]
                kk = max(k, len(row.spectrum.eigenvalues))
                replacements[c.id] = compute_spectrum(
                    shape, k=kk, degree=degree, bc=row.spectrum.boundary, estimate_errors=True
                )
            except (ValueError, OSError) as err:
                done.append(f"--refine: #{c.id} {c.name} could not be recomputed from {row.spectrum.source!r}: {err}")
        how = f" on meshes subdivided ×{levels}" if levels else ""
        done.append(
            f"--refine: the suspect and {len(replacements)} stored shape(s) recomputed at P{degree}{how} "
            f"({suspect.n_dofs} DOFs; error estimates from P{degree + 1}); nothing stored"
        )
        result = identify(suspect, db, replacements=replacements, **options)
        if result.verdict != "undetermined":
            break
    return suspect, result, done


def _mesh_maps(args, db, result, spectrum) -> tuple[dict, list[str]]:
    """:func:`shapedna.store.mesh_maps.mesh_ratios` for a suspect file that is a mesh (the one its spectrum is of)."""
    from ..store.mesh_maps import mesh_ratios

    if not is_polyhedral_source(args.input):
        return {}, []
    suspect = _suspect_shape(args)
    if spectrum.source_hash and suspect.content_hash() != spectrum.source_hash:
        return {}, [f"mesh map: {args.input} changed while it was read: no map"]
    return mesh_ratios(suspect, db, result.undecided)


def _ratio_of_files(a: str, b: str, args: argparse.Namespace) -> RatioBound | None:
    """The mesh map's bound of ``Λ(a)/Λ(b)`` when both inputs are mesh files with a cell-for-cell map."""
    if getattr(args, "no_map", False) or not (is_polyhedral_source(a) and is_polyhedral_source(b)):
        return None
    if read_if_spectrum(a) is not None or read_if_spectrum(b) is not None:
        return None
    options = read_options(args)
    return RatioBound.between(load_shape(a, options), load_shape(b, options))


def _suspect_shape(args: argparse.Namespace):
    """The suspect loaded as ``spectrum`` reads it (every reading option)."""
    return load_shape(args.input, read_options(args))


def _settings_from_store(args: argparse.Namespace, db) -> str | None:
    """Fill in the --degree and -k the user left out with those of the stored spectra of the suspect's kind.

    Returns what was chosen, for the output (``None`` when the user gave both).
    """
    if args.degree is not None and args.k is not None:
        return None
    from ..store.identify import suspect_settings

    shape = load_shape(args.input, read_options(args))
    found = suspect_settings(db, ProblemKind.of(shape.dim, args.bc, shape.has_boundary, shape.n_components))
    degree, k = (found.degree, found.k) if found else (1, 50)
    chosen = []
    if args.degree is None:
        args.degree = degree
        chosen.append(f"P{degree}")
    if args.k is None:
        args.k = k
        chosen.append(f"k = {k}")
    what = " and ".join(chosen)
    if found is None:
        return f"{what}: the defaults (the store holds no spectrum of the suspect's kind)"
    return (
        f"{what} as {found.count} of the {found.total} stored spectra of the suspect's kind "
        "(give --degree/-k to choose)"
    )


def cmd_verify(args: argparse.Namespace) -> int:
    """``shapedna verify``: the same-shape rule on the eigenvalues (exit 0 preserved, 3 changed, 4 undetermined)."""
    orig, conv = spectrum_of(args.original, args), spectrum_of(args.converted, args)
    result = verify(
        orig,
        conv,
        normalization=args.normalization,
        n=args.n,
        tolerance=args.tolerance,
        ignore_units=getattr(args, "ignore_units", False),
        ratio=_ratio_of_files(args.original, args.converted, args),
    )
    status = {"preserved": 0, "changed": NEGATIVE_VERDICT}.get(result.verdict, UNDETERMINED_VERDICT)
    if args.json:
        print(json.dumps({"original": args.original, "converted": args.converted, **result.to_dict()}, indent=1))
        return status
    print(f"# {args.original} ({orig.element}, {orig.n_dofs} DOFs)")
    print(f"# vs {args.converted} ({conv.element}, {conv.n_dofs} DOFs)")
    print(
        f"# {result.n} values, normalization {result.normalization}; exact eigenvalues within [λ − κe, λ − e], "
        f"κ = {' and '.join('none' if x == float('inf') else f'{x:g}' for x in result.decision.safety)};"
        f" τ = {result.tolerance:g} (RMS relative)"
    )
    print(f"{'i':>4}  {'original':>16} {'converted':>16} {'rel. diff':>10} {'bounds':>10}  within τ")
    for i in range(result.n):
        r, b = result.relative_difference[i], result.relative_budget[i]
        print(
            f"{i + 1:>4}  {result.values_original[i]:>16.10g} {result.values_converted[i]:>16.10g} "
            f"{r:>10.2e} {b:>10.2e}  {'yes' if r - b <= result.tolerance else 'NO'}"
        )
    for note in result.notes:
        print(f"# note: {note}")
    dec = result.decision
    print(f"verdict: {result.verdict} ({dec.reason})")
    return status
