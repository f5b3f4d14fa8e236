"""``shapedna plot spectrum`` and ``plot eigenfunction``: figures (matplotlib, extra 'plot')."""

from __future__ import annotations

import argparse

from ..geometry import load_shape
from .common import add_spectrum_options, spectrum_of

__all__ = ["add_plot_parser", "cmd_plot_eigenfunction", "cmd_plot_spectrum"]


def add_plot_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna plot`` and its figures."""
    pl = sub.add_parser("plot", help="figures: spectrum or eigenfunction")
    what = pl.add_subparsers(dest="what", metavar="WHAT")
    what.required = True
    ps = what.add_parser("spectrum", help="eigenvalues against index, with the Weyl line")
    ps.add_argument("inputs", metavar="INPUT", nargs="+")
    add_spectrum_options(ps)
    ps.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    ps.set_defaults(func=cmd_plot_spectrum)
    pe = what.add_parser("eigenfunction", help="an eigenfunction drawn on its surface, three views")
    pe.add_argument("input", metavar="INPUT")
    add_spectrum_options(pe)
    pe.add_argument("--index", type=int, default=1, help="which eigenfunction (0 = the lowest; default 1)")
    pe.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    pe.set_defaults(func=cmd_plot_eigenfunction)


def cmd_plot_spectrum(args: argparse.Namespace) -> int:
    """``shapedna plot spectrum``."""
    from ..plot import plot_spectrum  # lazy: only the figures need the plot module

    spectra = [spectrum_of(x, args) for x in args.inputs]
    print(f"# wrote {plot_spectrum(spectra, args.output, labels=args.inputs)}")
    return 0


def cmd_plot_eigenfunction(args: argparse.Namespace) -> int:
    """``shapedna plot eigenfunction``: the eigenvector's values at the vertices, on the surface."""
    from ..plot import plot_eigenfunction

    if not 0 <= args.index < args.k:
        raise ValueError(f"--index {args.index} needs -k > {args.index}")
    spectrum = spectrum_of(args.input, args, vectors=True)
    if spectrum.eigenvectors is None:
        raise ValueError("eigenfunctions need a shape, not a spectrum file without eigenvectors")
    shape = load_shape(args.input, h=args.h, resolution=args.resolution, height_scale=args.height_scale)
    pts, tris = shape.stacked_mesh()  # the vertices that Spectrum.vertex_dofs numbers
    values = spectrum.eigenvectors[spectrum.vertex_dofs[: len(pts)], args.index]
    lam = spectrum.eigenvalues[args.index]
    out = plot_eigenfunction(
        pts, tris, values, args.output, title=f"{spectrum.source}: eigenfunction {args.index}, λ = {lam:.6g}"
    )
    print(f"# wrote {out}")
    return 0
