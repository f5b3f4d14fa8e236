"""``shapedna db ...``: the fingerprint store — add (a batch run, in parallel with --jobs), list, show, query, map."""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from ..errors import ShapeDNAError
from ..fingerprint import DISTANCES, classical_mds, distance_matrix
from ..geometry.io import SHAPE_FILE_SUFFIXES
from ..solve import Spectrum
from .common import add_fingerprint_options, add_spectrum_options, existing_store, spectrum_of

__all__ = [
    "add_db_parser",
    "cmd_db_add",
    "cmd_db_export",
    "cmd_db_list",
    "cmd_db_mds",
    "cmd_db_query",
    "cmd_db_remove",
    "cmd_db_show",
]


def add_db_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``shapedna db`` and its actions."""
    db = sub.add_parser("db", help="the fingerprint store (SQLite): add, list, query")
    dbs = db.add_subparsers(dest="db_command", metavar="ACTION")
    dbs.required = True
    da = dbs.add_parser("add", help="compute and store spectra (failures are recorded, not fatal)")
    da.add_argument("inputs", metavar="INPUT", nargs="+", help="shapes, mesh files or spectrum JSON files")
    add_spectrum_options(da)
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
    add_spectrum_options(dq)
    add_fingerprint_options(dq)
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
    add_fingerprint_options(dm)
    dm.add_argument("--distance", default="euclidean", choices=DISTANCES, help="distance (default euclidean)")
    dm.add_argument("--bc", choices=("neumann", "dirichlet"), default="neumann", help="which spectra (default neumann)")
    dm.add_argument("--dim", type=int, choices=(2, 3), default=2, help="surfaces (2, default) or solids (3)")
    dm.add_argument("--matrix", help="also write the distance matrix as a heat map to this file")
    dm.add_argument("-o", "--output", required=True, help="figure file (.png, .svg or .pdf)")
    dm.set_defaults(func=cmd_db_mds)


def cmd_db_add(args: argparse.Namespace) -> int:
    """``shapedna db add``: compute what is missing (in parallel with --jobs), record failures and go on."""
    from ..store import Store  # lazy here and below: only the db commands open a store

    tags = tuple(t for t in args.tags.split(",") if t)
    options = {k: v for k, v in vars(args).items() if k != "func"}
    stored = failed = 0
    with Store(args.db) as db:
        sources = _expand_inputs(args.inputs)
        settings = (args.degree, args.bc, args.k)  # resume: what is stored with these settings is not computed again
        todo = [s for s in sources if not db.has_source(s, *settings, with_errors=args.estimate_errors)]
        progress = _Progress(len(todo))
        for i, (source, spectrum, error) in enumerate(_computed(todo, options, jobs=args.jobs), 1):
            if error is not None:
                db.record_failure(source, error)
                progress.step(f"[{i}/{len(todo)}] failed  {source}: {error}")
                failed += 1
            else:
                sid = db.add(spectrum, name=source, tags=tags)  # each result is committed as it arrives
                progress.step(f"[{i}/{len(todo)}] stored  {source} as #{sid}")
                stored += 1
        progress.close()
        skipped = len(sources) - len(todo)
        print(f"# {stored} stored, {failed} failed, {skipped} already there; {len(db)} shapes in {args.db}")
    return 0 if failed == 0 else 1


def _expand_inputs(items: Sequence[str]) -> list[str]:
    """Files, folders (their mesh/NURBS files) and glob patterns; anything else is a shape spec."""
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


def _computed(sources: Iterable[str], options: dict, *, jobs: int) -> Iterator[tuple[str, Spectrum | None, str | None]]:
    """``(source, spectrum, error)`` of every source as it is computed: in order with one job, else as finished."""
    todo = [(source, options) for source in sources]
    if jobs <= 1:
        yield from map(_compute_for_store, todo)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=jobs, initializer=_single_blas_thread) as pool:
        for future in as_completed([pool.submit(_compute_for_store, job) for job in todo]):
            yield future.result()


def _compute_for_store(job: tuple[str, dict]) -> tuple[str, Spectrum | None, str | None]:
    """Worker: the spectrum of one input, or the one-line error (run in a separate process)."""
    source, options = job
    try:
        return source, spectrum_of(source, argparse.Namespace(**options)), None
    except (ShapeDNAError, ValueError, OSError) as err:
        return source, None, " ".join(str(err).split())


_WORKER_LIMITS: list = []


def _single_blas_thread() -> None:
    """Worker initializer: one BLAS thread per process (N workers on N cores, no oversubscription).

    Environment variables cover BLAS libraries loaded later; threadpoolctl (extra
    ``fast``) those already loaded, including SciPy's own OpenBLAS, imported first.
    """
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    import scipy.linalg  # noqa: F401  (load SciPy's LAPACK/BLAS now, so that the limit reaches it)

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    _WORKER_LIMITS.append(threadpool_limits(1))


class _Progress:
    """A progress bar on stderr (when it is a terminal) under the per-item lines printed on stdout."""

    def __init__(self, total: int, *, width: int = 30) -> None:
        self.total, self.width, self.done = total, width, 0
        self.start = time.perf_counter()
        self.live = sys.stderr.isatty() and total > 0

    def step(self, line: str) -> None:
        """Print ``line`` and advance the bar by one."""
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


def cmd_db_show(args: argparse.Namespace) -> int:
    """``shapedna db show``."""
    from ..store import Store

    with Store(existing_store(args.db)) as db:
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

    with Store(existing_store(args.db)) as db:
        gone = [i for i in args.ids if db.remove(i)]
    print(f"removed {len(gone)} of {len(args.ids)}")
    return 0 if len(gone) == len(args.ids) else 1


def cmd_db_export(args: argparse.Namespace) -> int:
    """``shapedna db export``."""
    from ..store import Store

    with Store(existing_store(args.db)) as db:
        print(f"wrote {db.export(args.file)} ({len(db)} shapes)")
    return 0


def cmd_db_list(args: argparse.Namespace) -> int:
    """``shapedna db list``."""
    from ..store import Store

    with Store(existing_store(args.db)) as db:
        for row in db.all():
            s = row.spectrum
            print(f"#{row.id:<5} {row.name:<40} P{s.degree} {s.boundary:<9} k={len(s):<4} {' '.join(row.tags)}")
    return 0


def cmd_db_query(args: argparse.Namespace) -> int:
    """``shapedna db query``: nearest stored shapes."""
    from ..store import Store

    spectrum = spectrum_of(args.input, args)
    with Store(existing_store(args.db)) as db:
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
    """``shapedna db mds``: the store's fingerprints → classical MDS → figure."""
    from ..plot import plot_distance_matrix, plot_mds, short_names
    from ..store import Store

    problem = (args.dim, args.bc == "dirichlet")  # the kind --bc asks for (Spectrum.problem)
    with Store(existing_store(args.db)) as db:
        n = args.n or db.min_nonzero_count(problem)
        if n < 1:
            raise ValueError(f"{args.db} holds no {args.dim}-D {args.bc} spectra (see --bc, --dim)")
        ids, mat = db.fingerprint_matrix(n, normalization=args.normalization, reweight=args.reweight, problem=problem)
        rows = [db.get(int(i)) for i in ids]
    if len(rows) < 3:
        raise ValueError(f"an MDS map needs at least 3 shapes; {args.db} has {len(rows)} of this kind")
    d = distance_matrix(mat, method=args.distance)
    coords, explained = classical_mds(d)
    labels = short_names([r.name for r in rows])  # file names, not their folders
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
