"""``shapedna`` command line: ``main(argv) -> int``; each subcommand is a function."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from .. import __version__
from ..errors import ShapeDNAError
from ..fingerprint import DISTANCES, SAME_SHAPE_THRESHOLD
from ..geometry.shapes import SHAPES

__all__ = ["build_parser", "main"]


def _shape_help() -> str:
    rows = [f"  {name:<10} {info.description}" for name, info in SHAPES.items()]
    return "built-in shapes (INPUT = NAME or NAME:key=value,...):\n" + "\n".join(rows)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with all subcommands."""
    parser = argparse.ArgumentParser(
        prog="shapedna",
        description="Shape-DNA: Laplace–Beltrami spectra of surfaces by finite elements of degree 1–8.",
    )
    parser.add_argument("--version", action="version", version=f"shapedna {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    sp = sub.add_parser(
        "spectrum",
        help="compute the lowest eigenvalues of a shape",
        description="Compute the k lowest Laplace–Beltrami eigenvalues of a mesh file or a built-in shape.",
        epilog=_shape_help()
        + "\n\nmesh files: .off (native), .obj .ply .stl .vtk .vtu ... (via meshio, extra 'io')"
        + "\nNURBS patches: .json (see shapedna.geometry.nurbs); images: .png .jpg ... (height field, extra 'image')"
        + "\n\nexamples:\n  shapedna spectrum sphere:radius=2 --degree 2 -k 20\n"
        "  shapedna spectrum bunny.off -k 50 --output bunny.json\n"
        "  shapedna spectrum rectangle:a=1,b=2 --bc dirichlet --h 0.05 --output rect.ev",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sp.add_argument("input", metavar="INPUT", help="mesh file or built-in shape spec, e.g. torus:R=2,r=1")
    _spectrum_options(sp)
    sp.add_argument("-o", "--output", help="write the spectrum to FILE (.json, .csv or .ev by extension)")
    sp.add_argument("--vectors", action="store_true", help="also compute eigenvectors (written to .json/.ev)")
    sp.add_argument(
        "--solid",
        action="store_true",
        help="fingerprint the solid enclosed by the closed surface INPUT (TetGen mesh, target edge --h; extra 'solid')",
    )
    sp.set_defaults(func=cmd_spectrum)

    fp = sub.add_parser(
        "fingerprint",
        help="normalized, truncated spectrum as JSON",
        description="Compute (or read) a spectrum and turn it into a fingerprint. INPUT may also be a spectrum "
        "JSON written by `shapedna spectrum --output`.",
    )
    fp.add_argument("input", metavar="INPUT", help="shape (as for `spectrum`) or spectrum JSON")
    _spectrum_options(fp)
    _fingerprint_options(fp)
    fp.add_argument("-o", "--output", help="write the fingerprint JSON to FILE (default: stdout)")
    fp.set_defaults(func=cmd_fingerprint)

    cp = sub.add_parser(
        "compare",
        help="distances between two shapes and a verdict",
        description="Fingerprint two shapes (or spectrum JSON files) the same way and compare them under every "
        "distance. The verdict says 'same shape' when the mean relative difference of the fingerprint values is "
        "below --threshold.",
    )
    cp.add_argument("a", metavar="A")
    cp.add_argument("b", metavar="B")
    _spectrum_options(cp)
    _fingerprint_options(cp)
    cp.add_argument(
        "--threshold",
        type=float,
        default=SAME_SHAPE_THRESHOLD,
        help="mean relative difference below which A and B count as the same shape (default 0.01, i.e. 1 %%)",
    )
    cp.add_argument("--json", action="store_true", help="print the result as JSON")
    cp.set_defaults(func=cmd_compare)

    iv = sub.add_parser(
        "invariants",
        help="area, boundary length and Euler characteristic read off the spectrum",
        description="Estimate geometry from the heat trace of the spectrum (needs many accurate eigenvalues: the "
        "defaults are -k 300 and P3). Without --h/--resolution the mesh is refined until it has about 20 P-degree "
        "DOFs per eigenvalue (built-in shapes: smaller h; mesh files: midpoint subdivision, which keeps the "
        "polyhedral surface). The constant term c0 is chi/6 for smooth surfaces, the corner term "
        "sum (pi^2 - a^2)/(24 pi a) for polygons, and the cone sum for a mesh (shown as the discrete value). "
        "INPUT may be a spectrum JSON. The true values are shown when the shape knows them.",
    )
    iv.add_argument("input", metavar="INPUT")
    _spectrum_options(iv)
    iv.add_argument("-o", "--output", help="write the estimates as JSON to FILE")
    iv.set_defaults(func=cmd_invariants, k=300, degree=3)

    md = sub.add_parser(
        "mds",
        help="2-D map of many shapes (classical MDS of fingerprint distances)",
        description="Fingerprint every INPUT (same options for all), embed the distance matrix in the plane by "
        "classical MDS and plot it.",
    )
    md.add_argument("inputs", metavar="INPUT", nargs="+")
    _spectrum_options(md)
    _fingerprint_options(md)
    md.add_argument("--distance", default="euclidean", choices=DISTANCES, help="distance (default euclidean)")
    md.add_argument("--groups", help="comma-separated group name per INPUT (colours)")
    md.add_argument("--matrix", help="also write the distance matrix as a heat map to this file")
    md.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    md.set_defaults(func=cmd_mds)

    db = sub.add_parser("db", help="the fingerprint store (SQLite): add, list, query")
    dbs = db.add_subparsers(dest="db_command", metavar="ACTION")
    dbs.required = True
    da = dbs.add_parser("add", help="compute and store spectra (failures are recorded, not fatal)")
    da.add_argument("inputs", metavar="INPUT", nargs="+", help="shapes, mesh files or spectrum JSON files")
    _spectrum_options(da)
    da.add_argument("--db", default="shapedna.sqlite", help="store file (default shapedna.sqlite)")
    da.add_argument("--tags", default="", help="comma-separated tags")
    da.add_argument("--jobs", type=int, default=1, help="worker processes computing spectra (default 1)")
    da.set_defaults(func=cmd_db_add)
    dsh = dbs.add_parser("show", help="one stored shape")
    dsh.add_argument("id", type=int)
    dsh.add_argument("--db", default="shapedna.sqlite")
    dsh.set_defaults(func=cmd_db_show)
    drm = dbs.add_parser("remove", help="delete stored shapes")
    drm.add_argument("ids", type=int, nargs="+")
    drm.add_argument("--db", default="shapedna.sqlite")
    drm.set_defaults(func=cmd_db_remove)
    dex = dbs.add_parser("export", help="write the store to .json or .csv")
    dex.add_argument("file")
    dex.add_argument("--db", default="shapedna.sqlite")
    dex.set_defaults(func=cmd_db_export)
    dl = dbs.add_parser("list", help="stored shapes")
    dl.add_argument("--db", default="shapedna.sqlite")
    dl.set_defaults(func=cmd_db_list)
    dq = dbs.add_parser("query", help="rank stored shapes by fingerprint distance to INPUT")
    dq.add_argument("input", metavar="INPUT")
    _spectrum_options(dq)
    _fingerprint_options(dq)
    dq.add_argument("--db", default="shapedna.sqlite")
    dq.add_argument("--top", type=int, default=5)
    dq.add_argument("--distance", default="euclidean", choices=DISTANCES)
    dq.add_argument("--json", action="store_true", help="machine-readable result")
    dq.set_defaults(func=cmd_db_query)

    dm = dbs.add_parser(
        "mds",
        help="2-D map of the stored shapes (classical MDS), coloured by their first tag",
        description="Fingerprint every stored spectrum of one problem kind (--bc, --dim) alike, embed the "
        "distance matrix by classical MDS and plot it; shapes are grouped by their first tag.",
    )
    dm.add_argument("--db", default="shapedna.sqlite")
    _fingerprint_options(dm)
    dm.add_argument("--distance", default="euclidean", choices=DISTANCES, help="distance (default euclidean)")
    dm.add_argument("--bc", choices=("neumann", "dirichlet"), default="neumann", help="which spectra (default neumann)")
    dm.add_argument("--dim", type=int, choices=(2, 3), default=2, help="surfaces (2, default) or solids (3)")
    dm.add_argument("--matrix", help="also write the distance matrix as a heat map to this file")
    dm.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    dm.set_defaults(func=cmd_db_mds)

    idf = sub.add_parser(
        "identify",
        help="is SUSPECT a copy of a stored shape? (verdict with evidence)",
        description="Compute the suspect's spectrum with error estimates (degree p and p+1), rank the stored "
        "shapes by fingerprint distance and compare the nearest ones with a threshold calibrated from the "
        "estimated discretization error of both spectra: ‖b_suspect + b_stored‖₂ with b = |f(λ − 2e) − f(λ)|. "
        "Verdict: copy (exactly one stored shape within its threshold, the nearest), ambiguous (several: the "
        "numerical error is too large to tell them apart — refine or raise the degree), or no copy. "
        "Exit status 0 for a copy, 3 otherwise, 1 on error.",
    )
    idf.add_argument("input", metavar="SUSPECT", help="shape, mesh file or spectrum JSON with errors")
    _spectrum_options(idf)
    _fingerprint_options(idf, default="first")
    idf.add_argument("--db", default="shapedna.sqlite", help="store file (default shapedna.sqlite)")
    idf.add_argument("--top", type=int, default=5, help="stored shapes examined (default 5)")
    idf.add_argument(
        "--tolerance", type=float, default=0.0, help="accepted relative change of each value on top of the budget"
    )
    idf.add_argument("--json", action="store_true", help="print the verdict and its evidence as JSON")
    idf.set_defaults(func=cmd_identify, estimate_errors=True)

    vf = sub.add_parser(
        "verify",
        help="did a conversion preserve the shape? (per-eigenvalue error budget)",
        description="Compute both spectra with error estimates (degree p and p+1 on the same cells) and compare "
        "every eigenvalue: preserved when each relative difference is within the budget of both spectra "
        "(+ --tolerance). The default normalization 'none' counts a change of size or units as a change. "
        "Exit status 0 when preserved, 3 when changed, 1 on error.",
    )
    vf.add_argument("original", metavar="ORIGINAL")
    vf.add_argument("converted", metavar="CONVERTED")
    _spectrum_options(vf)
    _fingerprint_options(vf, default="none")
    vf.add_argument(
        "--tolerance", type=float, default=0.0, help="accepted relative change of each eigenvalue (default 0)"
    )
    vf.add_argument("--json", action="store_true", help="print the per-eigenvalue table and verdict as JSON")
    vf.set_defaults(func=cmd_verify, estimate_errors=True, k=30)

    from .demo import add_demo_parser

    add_demo_parser(sub)

    pl = sub.add_parser("plot", help="figures: spectrum or eigenfunction")
    what = pl.add_subparsers(dest="what", metavar="WHAT")
    what.required = True
    ps = what.add_parser("spectrum", help="eigenvalues against index, with the Weyl line")
    ps.add_argument("inputs", metavar="INPUT", nargs="+")
    _spectrum_options(ps)
    ps.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    ps.set_defaults(func=cmd_plot_spectrum)
    pe = what.add_parser("eigenfunction", help="an eigenfunction drawn on its surface, three views")
    pe.add_argument("input", metavar="INPUT")
    _spectrum_options(pe)
    pe.add_argument("--index", type=int, default=1, help="which eigenfunction (0 = the lowest; default 1)")
    pe.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    pe.set_defaults(func=cmd_plot_eigenfunction)
    return parser


def _fingerprint_options(p: argparse.ArgumentParser, default: str = "slope") -> None:
    from ..fingerprint import NORMALIZATIONS

    p.add_argument("--normalization", choices=NORMALIZATIONS, default=default, help=f"default {default}")
    p.add_argument("-n", type=int, default=None, help="number of values after dropping zero modes (default: all)")
    p.add_argument("--reweight", action="store_true", help="divide value i by i")


def _spectrum_options(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("-p", "--degree", type=int, default=1, help="Lagrange element degree p, 1–8 (default 1)")
    sp.add_argument("-k", type=int, default=50, help="number of eigenvalues (default 50)")
    sp.add_argument(
        "--bc", choices=("neumann", "dirichlet"), default="neumann", help="boundary condition (default neumann)"
    )
    size = sp.add_mutually_exclusive_group()
    size.add_argument("--h", type=float, help="target edge length of built-in shapes")
    size.add_argument("--resolution", type=int, help="mesh resolution of built-in shapes (divisions/level)")
    sp.add_argument(
        "--height-scale",
        type=float,
        default=0.1,
        help="for image INPUT: height of the brightest pixel over the unit-width image (default 0.1)",
    )
    sp.add_argument(
        "--repair",
        choices=("drop-degenerate",),
        help="repair on request: drop zero-area triangles (changes the mesh; reported)",
    )
    sp.add_argument("--allow-nonmanifold", action="store_true", help="accept edges shared by >2 triangles")
    sp.add_argument(
        "--backend",
        default="auto",
        choices=("auto", "cholespy", "cholmod", "superlu"),
        help="sparse factorization (default: fastest installed)",
    )
    sp.add_argument(
        "--check",
        default="auto",
        choices=("auto", "deflation", "inertia", "none"),
        help="completeness check of the eigensolver: auto (default) = none for the block solver (its blocks "
        "hold every multiplicity a mesh symmetry allows), deflation for ARPACK; deflation = a deflated Lanczos "
        "run; inertia = also count eigenvalues by Sylvester's law (slow)",
    )
    sp.add_argument(
        "--method",
        default="auto",
        choices=("auto", "block", "arpack", "lobpcg"),
        help="eigensolver: auto (default: block shift-invert Lanczos, LOBPCG+AMG for solids whose Cholesky factor "
        "would exceed 12 GB), block, ARPACK, or LOBPCG with AMG (extra 'amg')",
    )
    sp.add_argument(
        "--estimate-errors",
        action="store_true",
        help="also solve with degree p+1 on the same cells: error estimate λ(P_p) − λ(P_p+1) of every eigenvalue",
    )


def _spectrum_of(source, args: argparse.Namespace, *, vectors: bool = False):
    """A spectrum JSON file is read; anything else (a path, a spec or a loaded shape) is computed."""
    from ..pipeline import compute_spectrum
    from ..solve.spectrum_io import read_if_spectrum

    spec = read_if_spectrum(source)
    if spec is not None:
        return spec
    return compute_spectrum(
        source,
        k=args.k,
        degree=args.degree,
        bc=args.bc,
        vectors=vectors,
        h=args.h,
        resolution=args.resolution,
        repair=args.repair,
        allow_nonmanifold=args.allow_nonmanifold,
        backend=args.backend,
        check=args.check,
        method=args.method,
        height_scale=args.height_scale,
        estimate_errors=getattr(args, "estimate_errors", False),
        solid=getattr(args, "solid", False),
    )


def cmd_spectrum(args: argparse.Namespace) -> int:
    """``shapedna spectrum``: print a table or write a file."""
    from ..solve.spectrum_io import SPECTRUM_FORMATS, write_spectrum

    if args.output and Path(args.output).suffix.lower() not in SPECTRUM_FORMATS:
        raise ValueError(f"--output must end in one of {', '.join(SPECTRUM_FORMATS)}, got {args.output!r}")
    spec = _spectrum_of(args.input, args, vectors=args.vectors)
    t = spec.timings
    info = spec.solver
    print(f"# {spec.source}: P{spec.degree}, {spec.n_dofs} DOFs, {spec.boundary}, area {spec.measure:.10g}")
    for note in spec.notes:
        print(f"# note: {note}")
    if info is not None:
        print(
            f"# solver: {info.method} ({info.backend}), check={info.check}, "
            f"recovered={info.n_recovered}, max backward error {info.max_residual:.1e}"
        )
    print("# time: " + ", ".join(f"{key} {val:.3f} s" for key, val in t.items()))
    if args.output:
        path = write_spectrum(spec, args.output, eigenvectors=args.vectors)
        print(f"# wrote {path}")
    if spec.errors is None:
        print(f"{'i':>5}  {'eigenvalue':>22}")
        for i, lam in enumerate(spec.eigenvalues):
            print(f"{i:>5}  {lam:>22.12g}")
        return 0
    print(f"{'i':>5}  {'eigenvalue':>22}  {'estimated error':>16}")
    for i, (lam, err) in enumerate(zip(spec.eigenvalues, spec.errors, strict=True)):
        print(f"{i:>5}  {lam:>22.12g}  {err:>16.3g}")
    return 0


def cmd_fingerprint(args: argparse.Namespace) -> int:
    """``shapedna fingerprint``: JSON to stdout or a file."""
    import json

    from ..fingerprint import fingerprint

    fp = fingerprint(_spectrum_of(args.input, args), normalization=args.normalization, n=args.n, reweight=args.reweight)
    text = json.dumps(fp.to_dict(), indent=1)
    if args.output:
        Path(args.output).write_text(text + "\n")
        print(f"wrote {args.output}: {fp.n} values, {fp.normalization} normalization")
    else:
        print(text)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """``shapedna compare``: every distance, and a verdict with its threshold."""
    import json

    from ..fingerprint import compare_spectra

    sa, sb = _spectrum_of(args.a, args), _spectrum_of(args.b, args)
    result = compare_spectra(
        sa, sb, normalization=args.normalization, n=args.n, reweight=args.reweight, threshold=args.threshold
    )
    if args.json:
        print(json.dumps({"a": args.a, "b": args.b, **result.to_dict()}, indent=1))
        return 0
    print(f"# {args.a} vs {args.b}: {result.n} values, {args.normalization} normalization")
    for m, d in result.distances.items():
        print(f"{m:>12}  {d:.6g}")
    print(
        f"mean relative difference {result.mean_relative_difference:.3g} {'<' if result.same else '≥'} "
        f"threshold {args.threshold:g}: {result.verdict}"
    )
    return 0


def _invariants_shape(args: argparse.Namespace):
    """The shape for ``invariants``: refined for k accurate eigenvalues unless --h/--resolution is given."""
    from ..pipeline import load_shape, refine_for_eigenvalues

    kw = {"repair": args.repair, "height_scale": args.height_scale}
    if args.h is not None or args.resolution is not None:
        return load_shape(args.input, h=args.h, resolution=args.resolution, **kw), None
    return refine_for_eigenvalues(args.input, args.k, args.degree, **kw)


def cmd_invariants(args: argparse.Namespace) -> int:
    """``shapedna invariants``: a table of estimates ± uncertainty next to the true values."""
    import json

    from ..fingerprint import heat_trace_invariants, solid_heat_trace_invariants
    from ..geometry.mesh import TriangleMesh
    from ..geometry.subdivision import cone_constant_term
    from ..solve.spectrum_io import read_if_spectrum

    refined, true_c0 = None, None
    spec = read_if_spectrum(args.input)
    if spec is None:
        shape, refined = _invariants_shape(args)
        if isinstance(shape, TriangleMesh):
            true_c0 = cone_constant_term(shape)
        spec = _spectrum_of(shape, args)
    if spec.dim == 3:
        solid = solid_heat_trace_invariants(spec.eigenvalues, boundary=spec.boundary)
        print(f"# {spec.source}: {len(spec)} eigenvalues of a solid, {spec.boundary}")
        print(
            f"volume        {solid.volume.value:.8g} ± {solid.volume.uncertainty:.2g}   (discrete: {spec.measure:.8g})"
        )
        print(f"surface area  {solid.surface_area.value:.8g} ± {solid.surface_area.uncertainty:.2g}")
        if args.output:
            Path(args.output).write_text(json.dumps(solid.to_dict(), indent=1) + "\n")
            print(f"# wrote {args.output}")
        return 0
    inv = heat_trace_invariants(spec)
    polygon = str(args.input).lower().startswith("polygon:")
    lo, hi = inv.window
    print(
        f"# {spec.source}: {len(spec)} eigenvalues, P{spec.degree}, {spec.n_dofs} DOFs, {spec.boundary}, "
        f"window t ∈ [{lo:.3g}, {hi:.3g}]"
    )
    if refined:
        print(f"# refined for the heat trace: {refined}")
    rows = [("area", inv.area, spec.measure)]
    if inv.boundary_length is not None:
        rows.append(("boundary length", inv.boundary_length, None))
    rows.append(("corner term c0" if polygon else "constant term c0", inv.constant_term, true_c0))
    if not polygon:
        rows.append(("euler characteristic", inv.euler_characteristic, None if true_c0 is None else 6 * true_c0))
    print(f"{'invariant':<22} {'estimate':>14} {'± uncertainty':>14} {'discrete shape':>16}")
    for name, e, true in rows:
        shown = f"{true:>16.8g}" if true is not None else f"{'':>16}"
        print(f"{name:<22} {e.value:>14.8g} {e.uncertainty:>14.2g} {shown}")
    if polygon:
        print("# a polygon's c0 is its corner term Σ (π² − α²)/(24πα), not χ/6")
    else:
        print(
            f"χ rounded: {inv.chi} ({'confident' if inv.chi_confident else 'not confident'}); "
            f"Weyl-slope area {inv.weyl_area:.6g}"
        )
    if args.output:
        out = inv.to_dict()
        out["constant_term_meaning"] = "corner term" if polygon else "euler_characteristic / 6"
        if true_c0 is not None:
            out["mesh_constant_term"] = true_c0
        Path(args.output).write_text(json.dumps(out, indent=1) + "\n")
        print(f"# wrote {args.output}")
    return 0


def cmd_mds(args: argparse.Namespace) -> int:
    """``shapedna mds``: fingerprints → distance matrix → classical MDS → figure."""
    import numpy as np

    from ..fingerprint import classical_mds, distance_matrix, fingerprint
    from ..plot import plot_distance_matrix, plot_mds

    spectra = [_spectrum_of(x, args) for x in args.inputs]
    n = args.n or min(s.n_nonzero for s in spectra)
    fps = [fingerprint(s, normalization=args.normalization, n=n, reweight=args.reweight) for s in spectra]
    d = distance_matrix(np.array([f.values for f in fps]), method=args.distance)
    coords, explained = classical_mds(d)
    labels = [Path(x).stem if Path(x).is_file() else x for x in args.inputs]
    groups = args.groups.split(",") if args.groups else None
    if groups is not None and len(groups) != len(labels):
        raise ValueError(f"--groups names {len(groups)} groups for {len(labels)} inputs")
    path, _ = plot_mds(coords, labels, args.output, explained=explained, groups=groups)
    print(
        f"# {len(fps)} fingerprints, n = {n}, {args.normalization}, {args.distance}; "
        f"{100 * explained:.1f} % of the variance in 2-D"
    )
    for lab, (x, y) in zip(labels, coords, strict=True):
        print(f"{lab:<30} {x:>12.6g} {y:>12.6g}")
    print(f"# wrote {path}")
    if args.matrix:
        print(f"# wrote {plot_distance_matrix(d, labels, args.matrix)}")
    return 0


def _expand_inputs(items: Sequence[str]) -> list[str]:
    """Files, folders (their mesh/NURBS files) and glob patterns; anything else is a shape spec."""
    import glob

    from ..geometry.io import SHAPE_FILE_SUFFIXES

    out: list[str] = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            out += sorted(str(p) for p in path.iterdir() if p.suffix.lower() in SHAPE_FILE_SUFFIXES)
        elif any(c in item for c in "*?[") and not path.exists():
            out += sorted(glob.glob(item))
        else:
            out.append(item)
    return out


_WORKER_LIMITS: list = []


def _single_blas_thread() -> None:
    """Worker initializer: one BLAS thread per process (N workers on N cores, no oversubscription).

    Environment variables cover BLAS libraries loaded later; threadpoolctl (extra
    ``fast``) those already loaded, including SciPy's own OpenBLAS, imported first.
    """
    import os

    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    import scipy.linalg  # noqa: F401  (load SciPy's LAPACK/BLAS now, so that the limit reaches it)

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    _WORKER_LIMITS.append(threadpool_limits(1))


def _compute_for_store(job: tuple[str, dict]) -> tuple[str, object, str | None]:
    """Worker: the spectrum of one input, or the one-line error (run in a separate process)."""
    from ..errors import ShapeDNAError

    source, options = job
    try:
        return source, _spectrum_of(source, argparse.Namespace(**options)), None
    except (ShapeDNAError, ValueError, OSError) as err:
        return source, None, " ".join(str(err).split())


class _Progress:
    """A progress bar on stderr (when it is a terminal) under the per-item lines printed on stdout."""

    def __init__(self, total: int, *, width: int = 30) -> None:
        import time

        self.total, self.width, self.done = total, width, 0
        self.start = time.perf_counter()
        self.live = sys.stderr.isatty() and total > 0

    def step(self, line: str) -> None:
        """Print ``line`` and advance the bar by one."""
        import time

        self.done += 1
        if self.live:
            sys.stderr.write("\r\033[K")
        print(line, flush=True)
        if not self.live:
            return
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        filled = int(self.width * self.done / self.total)
        bar = "#" * filled + "." * (self.width - filled)
        sys.stderr.write(f"[{bar}] {self.done}/{self.total}  {elapsed:.0f} s elapsed, ~{eta:.0f} s left")
        sys.stderr.flush()

    def close(self) -> None:
        """End the bar's line."""
        if self.live:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


def cmd_db_add(args: argparse.Namespace) -> int:
    """``shapedna db add``: compute what is missing (in parallel with --jobs), record failures and go on."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from ..store import Store

    tags = tuple(t for t in args.tags.split(",") if t)
    options = {k: v for k, v in vars(args).items() if k != "func"}
    ok = failed = skipped = 0
    with Store(args.db) as db:
        todo = []
        for source in _expand_inputs(args.inputs):
            if db.has_source(source, args.degree, args.bc, args.k, with_errors=args.estimate_errors):
                skipped += 1  # resume: already computed with these settings
            else:
                todo.append((source, options))
        progress = _Progress(len(todo))

        def store(i: int, source: str, spec, error: str | None) -> None:
            nonlocal ok, failed
            if error is not None:
                db.record_failure(source, error)
                progress.step(f"[{i}/{len(todo)}] failed  {source}: {error}")
                failed += 1
            else:
                sid = db.add(spec, name=source, tags=tags)  # each result is committed as it arrives
                progress.step(f"[{i}/{len(todo)}] stored  {source} as #{sid}")
                ok += 1

        if args.jobs <= 1:
            for i, job in enumerate(todo, 1):
                store(i, *_compute_for_store(job))
        else:
            with ProcessPoolExecutor(max_workers=args.jobs, initializer=_single_blas_thread) as pool:
                futures = [pool.submit(_compute_for_store, job) for job in todo]
                for i, fut in enumerate(as_completed(futures), 1):
                    store(i, *fut.result())
        progress.close()
        print(f"# {ok} stored, {failed} failed, {skipped} already there; {len(db)} shapes in {args.db}")
    return 0 if failed == 0 else 1


def cmd_db_show(args: argparse.Namespace) -> int:
    """``shapedna db show``."""
    from ..store import Store

    with Store(_existing(args.db)) as db:
        row = db.get(args.id)
    s = row.spectrum
    print(f"#{row.id} {row.name} ({s.source}); tags: {' '.join(row.tags) or '-'}")
    print(
        f"P{s.degree}, {s.n_dofs} DOFs, {s.boundary}, dim {s.dim}, measure {s.measure:.10g}, hash {s.source_hash[:16]}"
    )
    print("eigenvalues: " + " ".join(f"{x:.8g}" for x in s.eigenvalues))
    return 0


def cmd_db_remove(args: argparse.Namespace) -> int:
    """``shapedna db remove``."""
    from ..store import Store

    with Store(_existing(args.db)) as db:
        gone = [i for i in args.ids if db.remove(i)]
    print(f"removed {len(gone)} of {len(args.ids)}")
    return 0 if len(gone) == len(args.ids) else 1


def cmd_db_export(args: argparse.Namespace) -> int:
    """``shapedna db export``."""
    from ..store import Store

    with Store(_existing(args.db)) as db:
        print(f"wrote {db.export(args.file)} ({len(db)} shapes)")
    return 0


def _existing(path: str) -> str:
    if not Path(path).is_file():
        raise FileNotFoundError(f"store not found: {path}")
    return path


def cmd_db_list(args: argparse.Namespace) -> int:
    """``shapedna db list``."""
    from ..store import Store

    with Store(_existing(args.db)) as db:
        for row in db.all():
            s = row.spectrum
            print(f"#{row.id:<5} {row.name:<40} P{s.degree} {s.boundary:<9} k={len(s):<4} {' '.join(row.tags)}")
    return 0


def cmd_db_query(args: argparse.Namespace) -> int:
    """``shapedna db query``: nearest stored shapes."""
    import json

    from ..store import Store

    spec = _spectrum_of(args.input, args)
    with Store(_existing(args.db)) as db:
        hits = db.query(spec, top=args.top, normalization=args.normalization, n=args.n, method=args.distance)
    if args.json:
        print(
            json.dumps(
                [{"id": h.id, "name": h.name, "source": h.spectrum.source, "distance": d} for d, h in hits], indent=1
            )
        )
        return 0
    for rank, (d, h) in enumerate(hits, 1):
        print(f"{rank:>3}. {h.name:<40} distance {d:.6g}")
    return 0


def cmd_db_mds(args: argparse.Namespace) -> int:
    """``shapedna db mds``: the store's fingerprints → classical MDS → figure."""
    from ..fingerprint import classical_mds, distance_matrix
    from ..plot import plot_distance_matrix, plot_mds
    from ..store import Store

    problem = (args.dim, args.bc == "dirichlet")
    with Store(_existing(args.db)) as db:
        n = args.n or db.min_nonzero_count(problem)
        if n < 1:
            raise ValueError(f"{args.db} holds no {args.dim}-D {args.bc} spectra (see --bc, --dim)")
        ids, mat = db.fingerprint_matrix(n, normalization=args.normalization, reweight=args.reweight, problem=problem)
        rows = [db.get(int(i)) for i in ids]
    if len(rows) < 3:
        raise ValueError(f"an MDS map needs at least 3 shapes; {args.db} has {len(rows)} of this kind")
    d = distance_matrix(mat, method=args.distance)
    coords, explained = classical_mds(d)
    labels = [r.name for r in rows]
    groups = [r.tags[0] if r.tags else "untagged" for r in rows]
    path, _ = plot_mds(coords, labels, args.output, explained=explained, groups=groups)
    print(
        f"# {len(rows)} stored shapes, n = {n}, {args.normalization}, {args.distance}; "
        f"{100 * explained:.1f} % of the variance in 2-D"
    )
    print(f"# wrote {path}")
    if args.matrix:
        print(f"# wrote {plot_distance_matrix(d, labels, args.matrix)}")
    return 0


#: Exit status of identify/verify when the verdict is negative (1 is an error, 2 a usage error).
NEGATIVE_VERDICT = 3


def cmd_identify(args: argparse.Namespace) -> int:
    """``shapedna identify``: copy / ambiguous / no copy, with the evidence."""
    import json

    from ..store import Store, identify

    spec = _spectrum_of(args.input, args)
    with Store(_existing(args.db)) as db:
        result = identify(spec, db, normalization=args.normalization, n=args.n, top=args.top, tolerance=args.tolerance)
    if args.json:
        print(json.dumps({"suspect": args.input, **result.to_dict()}, indent=1))
    else:
        print(f"# {args.input}: P{spec.degree}, {spec.n_dofs} DOFs; {result.n} values, {result.normalization}")
        print(f"{'rank':>4}  {'id':>6}  {'name':<44} {'distance':>10} {'threshold':>10}  within")
        for rank, c in enumerate(result.candidates, 1):
            mark = "yes" if c.within else "no"
            own = "" if c.stored_budget else " (suspect's budget)"
            print(f"{rank:>4}  #{c.id:<5}  {c.name[:44]:<44} {c.distance:>10.3g} {c.threshold:>10.3g}  {mark}{own}")
        for note in result.notes:
            print(f"# note: {note}")
        if result.match is not None:
            m, r = result.match, result.runner_up
            gap = f"; runner-up #{r.id} {r.name} at {r.distance:.3g} (threshold {r.threshold:.3g})" if r else ""
            print(f"verdict: copy of #{m.id} {m.name} (distance {m.distance:.3g} ≤ {m.threshold:.3g}{gap})")
        else:
            print(f"verdict: {result.verdict}")
    return 0 if result.verdict == "copy" else NEGATIVE_VERDICT


def cmd_verify(args: argparse.Namespace) -> int:
    """``shapedna verify``: per-eigenvalue differences against the error budget of both spectra."""
    import json

    from ..fingerprint import SAFETY, verify

    orig, conv = _spectrum_of(args.original, args), _spectrum_of(args.converted, args)
    result = verify(orig, conv, normalization=args.normalization, n=args.n, tolerance=args.tolerance)
    if args.json:
        print(json.dumps({"original": args.original, "converted": args.converted, **result.to_dict()}, indent=1))
        return 0 if result.preserved else NEGATIVE_VERDICT
    print(f"# {args.original} (P{orig.degree}, {orig.n_dofs} DOFs)")
    print(f"# vs {args.converted} (P{conv.degree}, {conv.n_dofs} DOFs)")
    print(
        f"# {result.n} values, normalization {result.normalization}; budget = estimated error of both × {SAFETY:g}"
        f" + tolerance {result.tolerance:g}"
    )
    print(f"{'i':>4}  {'original':>16} {'converted':>16} {'rel. diff':>10} {'budget':>10}  ok")
    for i in range(result.n):
        r, b = result.relative_difference[i], result.relative_budget[i]
        print(
            f"{i + 1:>4}  {result.values_original[i]:>16.10g} {result.values_converted[i]:>16.10g} "
            f"{r:>10.2e} {b:>10.2e}  {'yes' if r <= b else 'NO'}"
        )
    for note in result.notes:
        print(f"# note: {note}")
    bad = result.failing
    detail = f": {len(bad)} of {result.n} values outside the budget (first: {bad[0]})" if len(bad) else ""
    print(f"verdict: {result.verdict}{detail}")
    return 0 if result.preserved else NEGATIVE_VERDICT


def cmd_plot_spectrum(args: argparse.Namespace) -> int:
    """``shapedna plot spectrum``."""
    from ..plot import plot_spectrum

    spectra = [_spectrum_of(x, args) for x in args.inputs]
    print(f"# wrote {plot_spectrum(spectra, args.output, labels=args.inputs)}")
    return 0


def cmd_plot_eigenfunction(args: argparse.Namespace) -> int:
    """``shapedna plot eigenfunction``: the eigenvector's values at the vertices, on the surface."""
    import numpy as np

    from ..geometry import ParametricSurface
    from ..pipeline import load_shape
    from ..plot import plot_eigenfunction

    if not 0 <= args.index < args.k:
        raise ValueError(f"--index {args.index} needs -k > {args.index}")
    spec = _spectrum_of(args.input, args, vectors=True)
    if spec.eigenvectors is None:
        raise ValueError("eigenfunctions need a shape, not a spectrum file without eigenvectors")
    shape = load_shape(args.input, h=args.h, resolution=args.resolution, height_scale=args.height_scale)
    if isinstance(shape, ParametricSurface):
        pts = np.vstack(shape.vertex_points())
        offsets = np.cumsum([0] + [len(p.uv) for p in shape.patches])
        tris = np.vstack([p.cells + o for p, o in zip(shape.patches, offsets, strict=False)])
    else:
        pts, tris = shape.points, shape.cells
    values = spec.eigenvectors[spec.vertex_dofs[: len(pts)], args.index]
    lam = spec.eigenvalues[args.index]
    out = plot_eigenfunction(
        pts, tris, values, args.output, title=f"{spec.source}: eigenfunction {args.index}, λ = {lam:.6g}"
    )
    print(f"# wrote {out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 error, 2 usage)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        sys.stderr.close()
        return 0
    except (ShapeDNAError, ValueError, OSError, ImportError) as err:
        msg = " ".join(str(err).split())
        print(f"shapedna: error: {msg}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("shapedna: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
