"""``shapedna plot spectrum`` and ``plot eigenfunction``: figures (matplotlib, extra 'plot')."""

from __future__ import annotations

import argparse

from .argument_groups import add_spectrum_options
from .argument_types import EIGENFUNCTION_INDEX
from .inputs import shape_of, spectrum_of

__all__ = ["add_plot_parser", "cmd_plot_eigenfunction", "cmd_plot_spectrum"]


def add_plot_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna plot`` and its figures."""
    pl = sub.add_parser("plot", help="figures: spectrum or eigenfunction")
    what = pl.add_subparsers(dest="what", metavar="WHAT")
    what.required = True
    ps = what.add_parser("spectrum", help="eigenvalues against index, with the Weyl line")
    ps.add_argument("inputs", metavar="INPUT", nargs="+")
    add_spectrum_options(ps)
    ps.add_argument(
        "--labels", help="legend names, comma-separated, one per INPUT (default: the inputs, without folders)"
    )
    ps.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    ps.set_defaults(func=cmd_plot_spectrum)
    pe = what.add_parser(
        "eigenfunction", help="an eigenfunction drawn on its surface (a solid: on its boundary), three views"
    )
    pe.add_argument("input", metavar="INPUT")
    add_spectrum_options(pe)
    pe.add_argument(
        "--index", type=EIGENFUNCTION_INDEX, default=1, help="which eigenfunction (0 = the lowest; default 1)"
    )
    pe.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    pe.set_defaults(func=cmd_plot_eigenfunction)


def cmd_plot_spectrum(args: argparse.Namespace) -> int:
    """``shapedna plot spectrum``."""
    from ..plot import check_figure_path, plot_spectrum, short_names  # lazy: only the figures need the plot module

    check_figure_path(args.output)
    labels = short_names(args.inputs)
    if args.labels is not None:
        labels = args.labels.split(",")
        if len(labels) != len(args.inputs):
            raise ValueError(f"--labels names {len(labels)} spectra for {len(args.inputs)} inputs")
    spectra = [spectrum_of(x, args) for x in args.inputs]
    print(f"# wrote {plot_spectrum(spectra, args.output, labels=labels)}")
    return 0


def cmd_plot_eigenfunction(args: argparse.Namespace) -> int:
    """``shapedna plot eigenfunction``: the eigenvector's values at the vertices, on the surface or solid's boundary."""
    from ..plot import check_figure_path, display_name, plot_eigenfunction

    check_figure_path(args.output)
    if not 0 <= args.index < args.k:
        raise ValueError(f"--index {args.index} needs -k > {args.index}")
    shape = shape_of(args.input, args)
    spectrum = spectrum_of(shape, args, vectors=True)
    pts, cells = shape.stacked_mesh()  # the vertices that Spectrum.vertex_dofs numbers
    values = spectrum.vertex_values(len(pts))[:, args.index]
    lam = spectrum.eigenvalues[args.index]
    title = f"{display_name(spectrum.source)}: eigenfunction {args.index}, λ = {lam:.6g}"
    print(f"# wrote {plot_eigenfunction(pts, cells, values, args.output, title=title)}")
    return 0
