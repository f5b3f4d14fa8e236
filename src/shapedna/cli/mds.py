"""``shapedna mds``: a 2-D map of the shapes given (a store's: ``shapedna db mds``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..fingerprint import DEFAULT_DISTANCE, DISTANCES, classical_mds, compared_length, distance_matrix, fingerprint
from .argument_groups import add_fingerprint_options, add_spectrum_options
from .inputs import spectrum_of
from .matrix_output import write_matrix

__all__ = ["add_mds_parser", "cmd_mds"]


def add_mds_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna mds``."""
    md = sub.add_parser(
        "mds",
        help="2-D map of many shapes (classical MDS of fingerprint distances)",
        description="Fingerprint every INPUT (same options for all), embed the distance matrix in the plane by "
        "classical MDS and plot it.",
    )
    md.add_argument("inputs", metavar="INPUT", nargs="+", help="shapes, spectrum files (.json, .ev), folders, globs")
    add_spectrum_options(md)
    add_fingerprint_options(md)
    md.add_argument(
        "--distance", default=DEFAULT_DISTANCE, choices=DISTANCES, help=f"distance (default {DEFAULT_DISTANCE})"
    )
    md.add_argument("--groups", help="comma-separated group name per INPUT (colours)")
    md.add_argument(
        "--matrix",
        help="also write the distance matrix: a heat map (.png, .svg, .pdf) or the numbers (.csv with the labels, "
        ".npy; '-': CSV on standard output)",
    )
    md.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    md.set_defaults(func=cmd_mds)


def _pairwise(spectra: list, args: argparse.Namespace) -> tuple[np.ndarray, list[int]]:
    """Distances of every pair on the pair's own common length (:func:`compared_length`), and the lengths."""
    m = len(spectra)
    d = np.zeros((m, m))
    lengths = [s.n_nonzero for s in spectra]
    for i in range(m):
        for j in range(i + 1, m):
            n = compared_length(lengths[i], lengths[j], n=args.n)
            fi, fj = (
                fingerprint(x, normalization=args.normalization, n=n, reweight=args.reweight)
                for x in (spectra[i], spectra[j])
            )
            d[i, j] = d[j, i] = distance_matrix(fi.values[None], fj.values[None], method=args.distance)[0, 0]
    return d, lengths


def cmd_mds(args: argparse.Namespace) -> int:
    """``shapedna mds``: fingerprints → distance matrix → classical MDS → figure (and the matrix)."""
    from ..plot import plot_mds

    spectra = [spectrum_of(x, args) for x in args.inputs]
    d, lengths = _pairwise(spectra, args)
    coords, explained = classical_mds(d)
    labels = [Path(x).stem if Path(x).is_file() else x for x in args.inputs]
    groups = args.groups.split(",") if args.groups else None
    if groups is not None and len(groups) != len(labels):
        raise ValueError(f"--groups names {len(groups)} groups for {len(labels)} inputs")
    path, _ = plot_mds(coords, labels, args.output, explained=explained, groups=groups)
    out = sys.stderr if args.matrix == "-" else sys.stdout
    span = f"n = {min(lengths)}" if len(set(lengths)) == 1 or args.n else f"n = {min(lengths)}–{max(lengths)} per pair"
    if args.n:
        span = f"n = {compared_length(*lengths, n=args.n)}"
    print(
        f"# {len(spectra)} fingerprints, {span}, {args.normalization}, {args.distance}; "
        f"{100 * explained:.1f} % of the variance in 2-D",
        file=out,
    )
    for lab, (x, y) in zip(labels, coords, strict=True):
        print(f"{lab:<30} {x:>12.6g} {y:>12.6g}", file=out)
    print(f"# wrote {path}", file=out)
    if args.matrix:
        written = write_matrix(d, labels, args.matrix)
        if written is not None:
            print(f"# wrote {written}", file=out)
    return 0
