"""``shapedna db ...``: the fingerprint store — add (a batch run, in parallel with --jobs or on a Dask cluster with
--scheduler), list, show, query, map, copy between SQLite and PostgreSQL.

The commands that only read (list, show, export, query, mds; identify too) open
the store read-only and write nothing to it.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys

from ..fingerprint import DEFAULT_DISTANCE, DISTANCES
from ..solve.spectrum import ProblemKind
from .argument_groups import add_fingerprint_options, add_spectrum_options, estimates_by_default
from .argument_types import SHAPE_COUNT, WORKER_COUNT
from .inputs import open_store, spectrum_of
from .matrix_output import write_matrix
from .options import compute_options
from .progress import Progress

__all__ = [
    "add_db_parser",
    "cmd_db_add",
    "cmd_db_copy",
    "cmd_db_export",
    "cmd_db_list",
    "cmd_db_mds",
    "cmd_db_query",
    "cmd_db_remove",
    "cmd_db_show",
]

#: The help of every ``--db`` of the store commands.
STORE_HELP = "store file, or postgresql://USER@HOST/DB (default shapedna.sqlite)"


def add_db_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna db`` and its actions."""
    db = sub.add_parser("db", help="the fingerprint store (SQLite or PostgreSQL): add, list, query, copy")
    dbs = db.add_subparsers(dest="db_command", metavar="ACTION")
    dbs.required = True
    da = dbs.add_parser("add", help="compute and store spectra (failures are recorded, not fatal)")
    da.add_argument(
        "inputs", metavar="INPUT", nargs="+", help="shapes, mesh files, spectrum files (.json, .ev), folders, globs"
    )
    add_spectrum_options(da)
    da.add_argument("--db", default="shapedna.sqlite", help=STORE_HELP)
    da.add_argument("--tags", default="", help="comma-separated tags")
    da.add_argument("--jobs", type=WORKER_COUNT, default=1, help="worker processes computing spectra (default 1)")
    da.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="compute on a Dask cluster instead (extra 'cluster'): tcp://HOST:8786, tls://HOST:8786 (certificates "
        "from Dask's configuration), or 'local' for a cluster of one-thread worker processes on this machine; "
        "input files must be readable by every worker at the same path",
    )
    da.add_argument(
        "--task-timeout",
        type=float,
        metavar="SECONDS",
        help="with --scheduler: end a worker whose task runs longer (the task is retried, then recorded as failed)",
    )
    estimates_by_default(
        da,
        "also solve with degree p+1 on the same cells (the default of db add: identify proves a copy only "
        "against stored rows with error estimates)",
        "store without error estimates (half the work; identify can then prove such rows neither the same nor "
        "different, only a mesh map can)",
    )
    da.set_defaults(func=cmd_db_add)
    dsh = dbs.add_parser("show", help="one stored shape")
    dsh.add_argument("id", type=int)
    dsh.add_argument("--db", default="shapedna.sqlite", help=STORE_HELP)
    dsh.set_defaults(func=cmd_db_show)
    drm = dbs.add_parser("remove", help="delete stored shapes")
    drm.add_argument("ids", type=int, nargs="+")
    drm.add_argument("--db", default="shapedna.sqlite", help=STORE_HELP)
    drm.set_defaults(func=cmd_db_remove)
    dex = dbs.add_parser(
        "export",
        help="write the store to .json or tidy .csv",
        description="Write every stored spectrum: .json (full records) or tidy CSV that pandas reads directly — "
        "wide (.csv: one row per spectrum, one column per eigenvalue lambda_0, lambda_1, ...) or long (.long.csv or "
        "--long: one row per eigenvalue). FILE '-' writes to standard output (--format, default json).",
    )
    dex.add_argument("file", metavar="FILE", nargs="?", help="the file to write ('-': standard output)")
    dex.add_argument("-o", "--output", help="the file to write, as FILE (as every other command writes)")
    dex.add_argument("--db", default="shapedna.sqlite", help=STORE_HELP)
    dex.add_argument("--long", action="store_true", help="CSV with one row per eigenvalue (as FILE.long.csv does)")
    dex.add_argument("--format", choices=("json", "csv"), help="format of FILE '-' (default json)")
    dex.set_defaults(func=cmd_db_export)
    dl = dbs.add_parser("list", help="stored shapes")
    dl.add_argument("--db", default="shapedna.sqlite", help=STORE_HELP)
    dl.set_defaults(func=cmd_db_list)
    dq = dbs.add_parser("query", help="rank stored shapes by fingerprint distance to INPUT")
    dq.add_argument("input", metavar="INPUT")
    add_spectrum_options(dq)
    add_fingerprint_options(dq)
    dq.add_argument("--db", default="shapedna.sqlite", help=STORE_HELP)
    dq.add_argument("--top", type=SHAPE_COUNT, default=5, help="nearest stored shapes to list (default 5)")
    dq.add_argument(
        "--distance", default=DEFAULT_DISTANCE, choices=DISTANCES, help=f"distance (default {DEFAULT_DISTANCE})"
    )
    dq.add_argument("--json", action="store_true", help="machine-readable result")
    estimates_by_default(
        dq,
        "also solve INPUT with degree p+1 on the same cells (the default): the nearest are then ranked again on "
        "the degree-(p+1) values of both sides where the stored rows have estimates, closer to the exact spectra",
        "rank on the computed values alone (half the work)",
    )
    dq.set_defaults(func=cmd_db_query)

    dm = dbs.add_parser(
        "mds",
        help="2-D map of the stored shapes (classical MDS), coloured by their first tag",
        description="Fingerprint every stored spectrum of one problem kind (--bc, --dim) alike, embed the "
        "distance matrix by classical MDS and plot it; shapes are grouped by their first tag.",
    )
    dm.add_argument("--db", default="shapedna.sqlite", help=STORE_HELP)
    add_fingerprint_options(dm)
    dm.add_argument(
        "--distance", default=DEFAULT_DISTANCE, choices=DISTANCES, help=f"distance (default {DEFAULT_DISTANCE})"
    )
    dm.add_argument("--bc", choices=("neumann", "dirichlet"), default="neumann", help="which spectra (default neumann)")
    dm.add_argument("--dim", type=int, choices=(2, 3), default=2, help="surfaces (2, default) or solids (3)")
    dm.add_argument(
        "--matrix",
        help="also write the distance matrix: a heat map (.png, .svg, .pdf) or the numbers (.csv with the names, "
        ".npy; '-': CSV on standard output)",
    )
    dm.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    dm.set_defaults(func=cmd_db_mds)

    dc = dbs.add_parser(
        "copy",
        help="copy a store into another (SQLite file ↔ PostgreSQL), exactly",
        description="Copy every stored spectrum of SOURCE into TARGET, byte for byte (eigenvalues, error estimates, "
        "names, tags, recipes), and the recorded failures; spectra TARGET already holds are left as they are. "
        "Either may be a SQLite file or a postgresql://USER@HOST/DB URL; TARGET is created if missing.",
    )
    dc.add_argument("source", metavar="SOURCE")
    dc.add_argument("target", metavar="TARGET")
    dc.set_defaults(func=cmd_db_copy)


def cmd_db_add(args: argparse.Namespace) -> int:
    """``shapedna db add``: compute what is missing (in parallel with --jobs or --scheduler), record failures, go on."""
    from ..batch import plan_additions

    tags = tuple(t for t in args.tags.split(",") if t)
    options = compute_options(args)
    stored = failed = replaced = raced = 0
    with open_store(args.db, readonly=False) as db, contextlib.ExitStack() as stack:
        sources = args.inputs  # folders and globs expanded before (cli.arguments.prepare)
        todo, stale = plan_additions(db, sources, options)
        if args.scheduler and todo:
            from ..batch import cluster_client, compute_on_cluster

            client = stack.enter_context(cluster_client(args.scheduler))
            results = compute_on_cluster(client, todo, options, time_limit=args.task_timeout)
        else:
            from ..batch import computed

            results = computed(todo, options, jobs=args.jobs)
        progress = Progress(len(todo))
        this_run: dict[int, str] = {}  # id -> the source that stored it in this run
        for i, (source, spectrum, error) in enumerate(results, 1):
            if error is not None:
                db.record_failure(source, error)
                said = error if source in error else f"{source}: {error}"  # the path once, not twice
                progress.step(f"[{i}/{len(todo)}] failed  {said}")
                failed += 1
                continue
            old = stale.get(source, [])
            sid, created = db.store(spectrum, name=source, tags=tags, replaces=old)  # committed as it arrives
            if not created:  # the same geometry: from another input of this run, or another writer meanwhile
                why = f"the same shape as {this_run[sid]}" if sid in this_run else "stored meanwhile by another run"
                progress.step(f"[{i}/{len(todo)}] already there  {source} as #{sid} ({why})")
                raced += 1
                continue
            this_run[sid] = source
            note = f" (replacing a stale row: {' '.join(f'#{j}' for j in old)})" if old else ""
            progress.step(f"[{i}/{len(todo)}] stored  {source} as #{sid}{note}")
            stored += 1
            replaced += bool(old)
        progress.close()
        db.pack()  # the new rows into the query snapshot (when there are enough of them)
        skipped = len(sources) - len(todo) + raced
        also = f" ({replaced} replacing stale rows)" if replaced else ""
        print(f"# {stored} stored{also}, {failed} failed, {skipped} already there; {len(db)} shapes in {db.location}")
    return 0 if failed == 0 else 1


def cmd_db_copy(args: argparse.Namespace) -> int:
    """``shapedna db copy SOURCE TARGET``: every row, byte for byte, between any two stores."""
    from ..store import copy_store

    with open_store(args.source, readonly=True) as src, open_store(args.target, readonly=False) as dst:
        copied, there = copy_store(src, dst)
        print(f"# {copied} copied, {there} already there; {len(dst)} shapes in {dst.location}")
    return 0


def cmd_db_show(args: argparse.Namespace) -> int:
    """``shapedna db show``."""
    with open_store(args.db, readonly=True) as db:
        row = db.get(args.id)
    s = row.spectrum
    print(f"#{row.id} {row.name} ({s.source}); tags: {' '.join(row.tags) or '-'}")
    print(
        f"{s.element}, {s.n_dofs} DOFs, {s.boundary}, dim {s.dim}, measure {s.measure:.10g}, hash {s.source_hash[:16]}"
    )
    if s.recipe:
        print(f"read by: {s.recipe}")
    print("eigenvalues: " + " ".join(f"{x:.8g}" for x in s.eigenvalues))
    return 0


def cmd_db_remove(args: argparse.Namespace) -> int:
    """``shapedna db remove``: exit 1 (one line naming them) when ids are not in the store."""
    with open_store(args.db, readonly=False) as db:
        gone = [i for i in args.ids if db.remove(i)]
    print(f"removed {len(gone)} of {len(args.ids)}")
    missing = [f"#{i}" for i in args.ids if i not in gone]
    if missing:
        print(
            f"shapedna: error: no stored shape {' '.join(missing)} in {_redacted(args.db)} (see `shapedna db list`)",
            file=sys.stderr,
        )
        return 1
    return 0


def cmd_db_export(args: argparse.Namespace) -> int:
    """``shapedna db export``: JSON or tidy CSV (wide or long), to a file or standard output."""
    from ..store.export import export_format, write_export

    if (args.file is None) == (args.output is None):
        raise ValueError("db export needs one file: FILE or -o FILE (not both)")
    args.file = args.file or args.output
    with open_store(args.db, readonly=True) as db:
        if args.file == "-":
            fmt = args.format or "json"
            write_export(db.all(), sys.stdout, fmt=fmt, long=args.long and fmt == "csv")
            return 0
        export_format(args.file, long=args.long)  # refuse --long with JSON before writing
        print(f"wrote {db.export(args.file, long=args.long)} ({len(db)} shapes)")
    return 0


def cmd_db_list(args: argparse.Namespace) -> int:
    """``shapedna db list``."""
    with open_store(args.db, readonly=True) as db:
        for row in db.all():
            s = row.spectrum
            kind = "solid  " if s.dim == 3 else "surface"
            print(f"#{row.id:<5} {row.name:<40} {kind} {s.element} {s.boundary:<9} k={len(s):<4} {' '.join(row.tags)}")
    return 0


def cmd_db_query(args: argparse.Namespace) -> int:
    """``shapedna db query``: nearest stored shapes."""
    import json

    with open_store(args.db, readonly=True) as db:  # opened first: a bad store is refused before the computation
        spectrum = spectrum_of(args.input, args)
        hits = db.query(spectrum, top=args.top, normalization=args.normalization, n=args.n, method=args.distance)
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
    """``shapedna db mds``: the store's map (:func:`shapedna.store.collection_map.collection_map`, what the web
    service shows) → figure, coordinates (and the matrix)."""
    from ..plot import plot_mds, short_names
    from ..store.collection_map import EXACT_LIMIT, collection_map

    problem = ProblemKind.of(args.dim, args.bc)  # the kind --bc asks for (Spectrum.problem)
    with open_store(args.db, readonly=True) as db:
        try:
            found = collection_map(
                db, problem=problem, normalization=args.normalization, n=args.n, distance=args.distance,
                reweight=args.reweight, exact_limit=math.inf if args.matrix else EXACT_LIMIT,
            )  # fmt: skip
        except ValueError as err:
            if "holds no comparable spectrum" not in str(err):
                raise
            raise ValueError(f"{db.location} holds no {args.dim}-D {args.bc} spectra (see --bc, --dim)") from None
        rows = db.get_many([int(i) for i in found.ids])
        counts = sorted({r.spectrum.n_nonzero for r in rows})
    if len(rows) < 3:
        raise ValueError(f"an MDS map needs at least 3 shapes; {_redacted(args.db)} has {len(rows)} of this kind")
    n = found.length or args.n or (counts[0] if len(counts) == 1 else f"{counts[0]}–{counts[-1]} per pair")
    labels = short_names([r.name for r in rows])  # file names, not their folders
    groups = [r.tags[0] if r.tags else "untagged" for r in rows]
    path, _ = plot_mds(found.coords, labels, args.output, explained=found.explained, groups=groups)
    out = sys.stderr if args.matrix == "-" else sys.stdout
    print(
        f"# {len(rows)} stored shapes, n = {n}, {args.normalization}, {args.distance}, {found.method}; "
        f"{100 * found.explained:.1f} % of the variance in 2-D",
        file=out,
    )
    for row, label, (x, y) in zip(rows, labels, found.coords, strict=True):
        print(f"{row.id:>6} {label:<30} {x:>12.6g} {y:>12.6g}", file=out)
    print(f"# wrote {path}", file=out)
    if args.matrix:
        written = write_matrix(found.distances, labels, args.matrix)
        if written is not None:
            print(f"# wrote {written}", file=out)
    return 0


def _redacted(location: str) -> str:
    """The store's name for a message (a URL without its password); the store backends load only here."""
    from ..store.urls import redact

    return redact(location)
