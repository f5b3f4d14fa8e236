"""Retrieval speed of a large store: build an N-shape store (SQLite, or PostgreSQL with --db), time ``query``.

Times are wall clock, with the process's CPU time beside them (on a shared machine the wall
clock counts other processes' turns; run it with OPENBLAS_NUM_THREADS=1 for one core's CPU time).
A store keeps the per-k eigenvalue matrices in memory between queries, and each fingerprint
setting (normalization, n) prepared once; the first query of a process reads the query snapshot
(timed separately, in a fresh process), the first query of a setting prepares it.

The stored spectra are the exact Dirichlet spectra (k = 50) of N rectangles with
distinct aspect ratios, so the ranking is known: the query (a rectangle of one
of the stored aspect ratios, at another size) must come back first; the top 10
are also checked against a float64 brute-force scan.

    python benchmarks/store_query.py              # 100,000 shapes
    python benchmarks/store_query.py --shapes 1000000 --keep /tmp/store-1m.sqlite
    python benchmarks/store_query.py --shapes 100000 --db postgresql://USER@HOST/DB
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from shapedna.geometry.known_spectra import rectangle_eigenvalues
from shapedna.solve import Spectrum
from shapedna.store import open_store


def rectangle_spectrum(b: float, k: int, scale: float = 1.0) -> Spectrum:
    """The exact Dirichlet spectrum of the rectangle ``scale × scale·b`` as a stored-like spectrum."""
    return Spectrum(
        eigenvalues=rectangle_eigenvalues(scale, scale * b, k, bc="dirichlet"),
        degree=1,
        n_dofs=0,
        boundary="dirichlet",
        measure=scale * scale * b,
        has_boundary=True,
        source=f"rectangle:a=1,b={b!r}",
        source_hash=f"rect-{b!r}",
    )


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _one_shot(location: str, b: float, k: int) -> None:
    """In a fresh process: open, one query, report (the child of --cold)."""
    t0 = time.perf_counter()
    query = rectangle_spectrum(b, k, scale=2.5)
    with open_store(location, readonly=True) as db:
        t, c = time.perf_counter(), time.process_time()
        hits = db.query(query, top=10, normalization="first", n=k)
        t_query, c_query = time.perf_counter() - t, time.process_time() - c
    print(
        json.dumps(
            {
                "query": t_query,
                "query_cpu": c_query,
                "process": time.perf_counter() - t0,
                "peak_mib": _peak_mib(),
                "found": hits[0][1].spectrum.source == query.source,
            }
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shapes", type=int, default=100_000)
    parser.add_argument("-k", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--keep", help="SQLite store file to (re)use instead of a temporary one")
    parser.add_argument("--db", help="a postgresql:// store to (re)use instead of SQLite")
    parser.add_argument("--one-shot", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    aspects = 1.0 + np.arange(args.shapes) * (3.0 / args.shapes)
    with tempfile.TemporaryDirectory() as tmp:
        location = args.db or str(Path(args.keep or Path(tmp) / "bench.sqlite"))
        if args.one_shot is not None:
            _one_shot(location, args.one_shot, args.k)
            return
        t0 = time.perf_counter()
        with open_store(location) as db:
            have = len(db)
            for lo in range(have, args.shapes, 50_000):
                db.add_many(rectangle_spectrum(float(b), args.k) for b in aspects[lo : lo + 50_000])
            db.pack(minimum=1)
            print(f"store: {len(db)} spectra, k = {args.k}, built in {time.perf_counter() - t0:.1f} s ({db.location})")
        target = int(0.37 * args.shapes)
        b = float(aspects[target])
        colds = []
        for _ in range(2):  # a fresh process each: imports, connection, snapshot read, preparation, scan
            out = subprocess.run(
                [sys.executable, __file__, "--one-shot", repr(b), "-k", str(args.k), "--shapes", str(args.shapes)]
                + (["--db", args.db] if args.db else ["--keep", location]),
                capture_output=True,
                text=True,
                check=True,
            )
            colds.append(json.loads(out.stdout.strip().splitlines()[-1]))
        for c in colds:
            print(
                f"first query of a fresh process: {c['query']:.3f} s, CPU {c['query_cpu']:.3f} s (whole process "
                f"{c['process']:.2f} s, "
                f"peak RSS {c['peak_mib']:.0f} MiB); nearest is the query's rectangle: {c['found']}"
            )
        query = rectangle_spectrum(b, args.k, scale=2.5)
        with open_store(location, readonly=True) as db:
            t = time.perf_counter()
            db.query(query, top=10, normalization="first", n=args.k)
            print(
                f"first query of a connection (reads the snapshot, prepares 'first'): {time.perf_counter() - t:.3f} s"
            )
            for norm in ("first", "slope", "area", "none"):
                t = time.perf_counter()
                db.query(query, top=10, normalization=norm, n=args.k)
                t_first = time.perf_counter() - t
                times, cpu, hits = [], [], []
                for _ in range(args.repeat):
                    t, c = time.perf_counter(), time.process_time()
                    hits = db.query(query, top=10, normalization=norm, n=args.k)
                    times.append(time.perf_counter() - t)
                    cpu.append(time.process_time() - c)
                ids, mat = db.fingerprint_matrix(args.k, normalization=norm, problem=query.problem)
                from shapedna.fingerprint import fingerprint

                q = fingerprint(query, normalization=norm, n=args.k).values
                d = np.sqrt(((np.log(mat) - np.log(q)) ** 2).mean(axis=1))  # the default distance, log-rms
                brute = ids[np.lexsort((ids, d))[:10]].tolist()
                del mat
                found = hits[0][1].spectrum.source == query.source
                same = [h.id for _, h in hits] == brute
                print(
                    f"query ({norm:>5}, n = {args.k}, top 10): first {t_first:.3f} s (prepares the setting), then "
                    f"median {np.median(times) * 1e3:.1f} ms (CPU {np.median(cpu) * 1e3:.1f} ms), "
                    f"best {min(times) * 1e3:.1f} ms over {args.repeat}; "
                    f"nearest is the query's rectangle: {found}; top 10 = brute force: {same}"
                )
            matrix = db._matrix()
            print(f"query matrix held: {matrix.nbytes / 2**20:.0f} MiB; peak RSS of this process {_peak_mib():.0f} MiB")


if __name__ == "__main__":
    main()
