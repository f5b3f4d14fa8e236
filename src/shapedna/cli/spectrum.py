"""``shapedna spectrum``, ``fingerprint`` and ``invariants``: one shape's spectrum and what is read off it."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TextIO

from ..compute import compute_spectrum
from ..fem.discretize import refine_for_eigenvalues
from ..fingerprint import (
    SolidInvariants,
    SurfaceInvariants,
    fingerprint,
    heat_trace_invariants,
    solid_heat_trace_invariants,
)
from ..geometry import load_shape
from ..geometry.catalog import SHAPES
from ..solve import Spectrum
from ..solve.spectrum_io import (
    CSV_HAS_NO_VECTORS,
    EIGENFUNCTION_FORMATS,
    SPECTRUM_FORMATS,
    check_eigenfunction_path,
    read_if_spectrum,
    spectrum_text,
    write_eigenfunctions,
    write_spectrum,
)
from .argument_groups import add_fingerprint_options, add_spectrum_options
from .inputs import spectrum_of
from .options import compute_options, read_options

__all__ = [
    "add_fingerprint_parser",
    "add_invariants_parser",
    "add_spectrum_parser",
    "cmd_fingerprint",
    "cmd_invariants",
    "cmd_spectrum",
]


def _shape_help() -> str:
    rows = [f"  {name:<10} {info.description}" for name, info in SHAPES.items()]
    return "built-in shapes (INPUT = NAME or NAME:key=value,...):\n" + "\n".join(rows)


def add_spectrum_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna spectrum``."""
    sp = sub.add_parser(
        "spectrum",
        help="compute the lowest eigenvalues of a shape",
        description="Compute the k lowest Laplace–Beltrami eigenvalues of a mesh file or a built-in shape.",
        epilog=_shape_help()
        + "\n\nmesh files: .off (native), .obj .ply .stl .vtk .vtu ... (via meshio, extra 'io')"
        + "\nNURBS patches: .json (see shapedna.geometry.parametric.nurbs); "
        "images: .png .jpg ... (height field, extra 'image')"
        + "\n\nexamples:\n  shapedna spectrum sphere:radius=2 --degree 2 -k 20\n"
        "  shapedna spectrum bunny.off -k 50 --output bunny.json\n"
        "  shapedna spectrum rectangle:a=1,b=2 --bc dirichlet --h 0.05 --output rect.ev\n"
        "  shapedna spectrum torus -p 2 -k 10 --vectors --output modes.vtu   # eigenfunctions for ParaView",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sp.add_argument("input", metavar="INPUT", help="mesh file or built-in shape spec, e.g. torus:R=2,r=1")
    add_spectrum_options(sp)
    sp.add_argument(
        "-o",
        "--output",
        help="write the spectrum to FILE (.json, .csv or .ev by extension; '-': standard output), or with --vectors "
        "the mesh with its eigenfunctions as point data (.vtu, .vtk or .ply; extra 'io')",
    )
    sp.add_argument(
        "--format", choices=("json", "csv", "ev"), help="format of -o - (default json); a file's follows its ending"
    )
    sp.add_argument(
        "--vectors",
        action="store_true",
        help="also compute eigenvectors (written to .json with the vertex map, .ev, or a mesh file; not .csv)",
    )
    sp.set_defaults(func=cmd_spectrum)


def add_fingerprint_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna fingerprint``."""
    fp = sub.add_parser(
        "fingerprint",
        help="normalized, truncated spectrum as JSON",
        description="Compute (or read) a spectrum and turn it into a fingerprint. INPUT may also be a spectrum "
        "JSON written by `shapedna spectrum --output`.",
    )
    fp.add_argument("input", metavar="INPUT", help="shape (as for `spectrum`) or spectrum JSON")
    add_spectrum_options(fp)
    add_fingerprint_options(fp)
    fp.add_argument("-o", "--output", help="write the fingerprint JSON to FILE (default, or '-': standard output)")
    fp.set_defaults(func=cmd_fingerprint)


def add_invariants_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna invariants`` (defaults -k 300, P3)."""
    iv = sub.add_parser(
        "invariants",
        help="area, boundary length and Euler characteristic read off the spectrum",
        description="Estimate geometry from the heat trace of the spectrum (needs many accurate eigenvalues: the "
        "defaults are -k 300 and P3). Without --h/--resolution the mesh is refined until it has about 20 P-degree "
        "DOFs per eigenvalue (built-in shapes: smaller h; mesh files: midpoint subdivision, which keeps the "
        "polyhedral surface). The constant term c0 is chi/6 for smooth surfaces, the corner term "
        "sum (pi^2 - a^2)/(24 pi a) for polygons, and the cone sum for a mesh (shown as the discrete value). "
        "INPUT may be a spectrum file (.json, .ev); one that states no element degree holds exact eigenvalues (no "
        "error column is fitted). The true values are shown when the shape knows them.",
    )
    iv.add_argument("input", metavar="INPUT")
    add_spectrum_options(iv)
    iv.add_argument("-o", "--output", help="write the estimates as JSON to FILE ('-': standard output)")
    iv.set_defaults(func=cmd_invariants, k=300, degree=3)


def _writes_mesh(args: argparse.Namespace) -> bool:
    """Whether ``--output`` is a mesh file for the eigenfunctions; refuses outputs that cannot be written."""
    if not args.output or args.output == "-":
        if args.output == "-" and args.vectors and (args.format or "json") == "csv":
            raise ValueError(CSV_HAS_NO_VECTORS.format(path="standard output"))
        return False
    ext = Path(args.output).suffix.lower()
    if ext in EIGENFUNCTION_FORMATS:
        if not args.vectors:
            raise ValueError(f"--output {args.output} writes the mesh with its eigenfunctions: add --vectors")
        return True
    if ext not in SPECTRUM_FORMATS:
        formats = ", ".join(SPECTRUM_FORMATS + EIGENFUNCTION_FORMATS)
        raise ValueError(f"--output must end in one of {formats}, got {args.output!r}")
    if ext == ".csv" and args.vectors:
        raise ValueError(CSV_HAS_NO_VECTORS.format(path=args.output))
    return False


def _components(n: int) -> str:
    return f"{n} component" + ("" if n == 1 else "s")


def cmd_spectrum(args: argparse.Namespace) -> int:
    """``shapedna spectrum``: print a table or write a file (``-o -``: the file on stdout, the table on stderr)."""
    options = compute_options(args)
    mesh_out = _writes_mesh(args)
    spectrum = read_if_spectrum(args.input)  # asked once: a spectrum file is printed as it is
    shape = None
    if spectrum is None:
        shape = load_shape(args.input, options["read"]) if mesh_out else args.input
        if mesh_out:
            check_eigenfunction_path(args.output, dim=shape.dim)  # before computing
        spectrum = compute_spectrum(shape, vectors=args.vectors, **options)
    elif mesh_out:
        raise ValueError(f"{args.input} is a spectrum file; eigenfunctions need the shape it was computed on")
    out = sys.stderr if args.output == "-" else sys.stdout
    t = spectrum.timings
    info = spectrum.solver
    print(
        f"# {spectrum.source}: {spectrum.element}, {spectrum.n_dofs} DOFs, {spectrum.boundary}, "
        f"{'volume' if spectrum.dim == 3 else 'area'} {spectrum.measure:.10g}, {_components(spectrum.n_components)}",
        file=out,
    )
    for note in spectrum.notes:
        print(f"# note: {note}", file=out)
    if info is not None:
        print(
            f"# solver: {info.method} ({info.backend}), check={info.check}, "
            f"recovered={info.n_recovered}, max backward error {info.max_residual:.1e}",
            file=out,
        )
    print("# time: " + ", ".join(f"{key} {val:.3f} s" for key, val in t.items()), file=out)
    if args.output == "-":
        sys.stdout.write(spectrum_text(spectrum, args.format or "json", eigenvectors=args.vectors))
    elif args.output:
        if mesh_out:
            path = write_eigenfunctions(spectrum, shape, args.output)
        else:
            path = write_spectrum(spectrum, args.output, eigenvectors=args.vectors)
        print(f"# wrote {path}", file=out)
    _print_table(spectrum, out)
    return 0


def _print_table(spectrum: Spectrum, out: TextIO) -> None:
    """The eigenvalues (and their estimated errors) as a table."""
    if spectrum.errors is None:
        print(f"{'i':>5}  {'eigenvalue':>22}", file=out)
        for i, lam in enumerate(spectrum.eigenvalues):
            print(f"{i:>5}  {lam:>22.12g}", file=out)
        return
    print(f"{'i':>5}  {'eigenvalue':>22}  {'estimated error':>16}", file=out)
    for i, (lam, err) in enumerate(zip(spectrum.eigenvalues, spectrum.errors, strict=True)):
        print(f"{i:>5}  {lam:>22.12g}  {err:>16.3g}", file=out)


def cmd_fingerprint(args: argparse.Namespace) -> int:
    """``shapedna fingerprint``: JSON to stdout or a file."""
    fp = fingerprint(spectrum_of(args.input, args), normalization=args.normalization, n=args.n, reweight=args.reweight)
    text = json.dumps(fp.to_dict(), indent=1)
    if args.output and args.output != "-":
        Path(args.output).write_text(text + "\n")
        print(f"wrote {args.output}: {fp.n} values, {fp.normalization} normalization")
    else:
        print(text)
    return 0


def _invariants_shape(args: argparse.Namespace) -> tuple[object, str | None]:
    """The shape for ``invariants``: refined for k accurate eigenvalues unless --h/--resolution is given."""
    options = read_options(args)
    shape = load_shape(args.input, options)
    if args.h is not None or args.resolution is not None:
        return shape, None
    return refine_for_eigenvalues(shape, args.k, args.degree, options=options, spec=args.input)


def cmd_invariants(args: argparse.Namespace) -> int:
    """``shapedna invariants``: a table of estimates ± uncertainty next to the true values."""
    refined, true_c0 = None, None
    spectrum = read_if_spectrum(args.input)
    if spectrum is None:
        shape, refined = _invariants_shape(args)
        true_c0 = shape.discrete_constant_term()
        spectrum = spectrum_of(shape, args)
    exact = spectrum.degree is None  # a spectrum file stating no degree: exact eigenvalues
    out = sys.stderr if args.output == "-" else sys.stdout
    if spectrum.dim == 3:
        solid = solid_heat_trace_invariants(spectrum.eigenvalues, boundary=spectrum.boundary)
        _print_solid(spectrum, solid, out)
        result = solid.to_dict()
    else:
        if exact:  # a bare array is taken as exact: no finite-element error column
            closed = not spectrum.has_boundary
            inv = heat_trace_invariants(spectrum.eigenvalues, boundary=spectrum.boundary, closed=closed)
        else:
            inv = heat_trace_invariants(spectrum)
        polygon = bool(spectrum.corner_term)
        _print_surface(spectrum, inv, polygon=polygon, refined=refined, true_c0=true_c0, exact=exact, out=out)
        result = inv.to_dict()
        result["constant_term_meaning"] = "corner term" if polygon else "euler_characteristic / 6"
        if true_c0 is not None:
            result["mesh_constant_term"] = true_c0
    text = json.dumps(result, indent=1) + "\n"
    if args.output == "-":
        sys.stdout.write(text)
    elif args.output:
        Path(args.output).write_text(text)
        print(f"# wrote {args.output}", file=out)
    return 0


def _print_solid(spectrum: Spectrum, solid: SolidInvariants, out: TextIO) -> None:
    """Volume and surface area with their uncertainties."""
    print(f"# {spectrum.source}: {len(spectrum)} eigenvalues of a solid, {spectrum.boundary}", file=out)
    print(
        f"volume        {solid.volume.value:.8g} ± {solid.volume.uncertainty:.2g}   (discrete: {spectrum.measure:.8g})",
        file=out,
    )
    print(f"surface area  {solid.surface_area.value:.8g} ± {solid.surface_area.uncertainty:.2g}", file=out)


def _print_surface(
    spectrum: Spectrum,
    inv: SurfaceInvariants,
    *,
    polygon: bool,
    refined: str | None,
    true_c0: float | None,
    exact: bool,
    out: TextIO,
) -> None:
    """The table of estimates next to the discrete shape's values; a polygon has a corner term, no χ."""
    lo, hi = inv.window
    kind = "exact (no element degree stated)" if exact else f"P{spectrum.degree}, {spectrum.n_dofs} DOFs"
    window = f"window t ∈ [{lo:.3g}, {hi:.3g}]"
    print(f"# {spectrum.source}: {len(spectrum)} eigenvalues, {kind}, {spectrum.boundary}, {window}", file=out)
    if refined:
        print(f"# refined for the heat trace: {refined}", file=out)
    rows = [("area", inv.area, spectrum.measure)]
    if inv.boundary_length is not None:
        rows.append(("boundary length", inv.boundary_length, None))
    rows.append(("corner term c0" if polygon else "constant term c0", inv.constant_term, true_c0))
    if not polygon:
        rows.append(("euler characteristic", inv.euler_characteristic, None if true_c0 is None else 6 * true_c0))
    print(f"{'invariant':<22} {'estimate':>14} {'± uncertainty':>14} {'discrete shape':>16}", file=out)
    for name, e, true in rows:
        shown = f"{true:>16.8g}" if true is not None and true == true else f"{'':>16}"
        print(f"{name:<22} {e.value:>14.8g} {e.uncertainty:>14.2g} {shown}", file=out)
    if polygon:
        print("# a polygon's c0 is its corner term Σ (π² − α²)/(24πα), not χ/6", file=out)
    else:
        print(
            f"χ rounded: {inv.chi} ({'confident' if inv.chi_confident else 'not confident'}); "
            f"Weyl-slope area {inv.weyl_area:.6g}",
            file=out,
        )
