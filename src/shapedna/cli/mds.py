"""``shapedna mds``: a 2-D map of shapes — of the INPUTs given, or of a whole store (``--db``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..fingerprint import DEFAULT_DISTANCE, DISTANCES, classical_mds, compared_length, distance_matrix, fingerprint
from .argument_groups import add_fingerprint_options, add_spectrum_options
from .inputs import open_store, spectrum_of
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
    md.add_argument(
        "inputs", metavar="INPUT", nargs="*", help="shapes, spectrum files (.json, .ev), folders, globs (or --db)"
    )
    md.add_argument(
        "--db",
        help="map every stored shape of the commonest kind instead (classical MDS; PCA above 2,000 shapes: "
        "shapedna.store.collection_map, what the web service's map shows)",
    )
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

    if args.db:
        if args.inputs:
            raise ValueError("give INPUTs or --db, not both")
        return _store_map(args)
    if not args.inputs:
        raise ValueError("give the shapes to map (INPUT ...) or a store (--db STORE)")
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


def _store_map(args: argparse.Namespace) -> int:
    """``mds --db``: the store's map by :func:`shapedna.store.collection_map.collection_map`."""
    from ..plot import plot_mds
    from ..store.collection_map import collection_map

    with open_store(args.db, readonly=True) as db:
        found = collection_map(db, normalization=args.normalization, n=args.n)
        rows = db.get_many([int(i) for i in found.ids])
    labels = [Path(r.name or r.spectrum.source).name or f"#{r.id}" for r in rows]
    path, _ = plot_mds(found.coords, labels, args.output, explained=found.explained)
    kind = f"{found.problem.dim}-D, {'Dirichlet' if found.problem.dirichlet else 'Neumann or closed'}"
    length = f", n = {found.length}" if found.length else ""
    print(
        f"# {len(rows)} stored shapes ({kind}), {found.method}{length}, {args.normalization}, log-rms; "
        f"{100 * found.explained:.1f} % of the variance in 2-D"
    )
    for row, label, (x, y) in zip(rows, labels, found.coords, strict=True):
        print(f"{row.id:>6} {label:<30} {x:>12.6g} {y:>12.6g}")
    print(f"# wrote {path}")
    return 0
