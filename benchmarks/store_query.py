"""Retrieval speed of a large store: build an N-shape SQLite store, time ``Store.query``.

A store keeps the per-k eigenvalue matrices in memory between queries; the first query of a
process, or after a write, reads them from the rows (timed separately).

The stored spectra are the exact Dirichlet spectra (k = 50) of N rectangles with
distinct aspect ratios, so the ranking is known: the query (a rectangle of one
of the stored aspect ratios, at another size) must come back first.

    python benchmarks/store_query.py              # 100,000 shapes
    python benchmarks/store_query.py --shapes 10000 --keep store.sqlite
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from shapedna.geometry.known_spectra import rectangle_eigenvalues
from shapedna.solve import Spectrum
from shapedna.store import Store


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shapes", type=int, default=100_000)
    parser.add_argument("-k", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--keep", help="store file to (re)use instead of a temporary one")
    args = parser.parse_args()
    aspects = 1.0 + np.arange(args.shapes) * (3.0 / args.shapes)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.keep or Path(tmp) / "bench.sqlite")
        t0 = time.perf_counter()
        with Store(path) as db:
            if len(db) < args.shapes:
                db.add_many(rectangle_spectrum(float(b), args.k) for b in aspects[len(db) :])
            t_build = time.perf_counter() - t0
            size = path.stat().st_size / 2**20
            print(f"store: {len(db)} spectra, k = {args.k}, {size:.0f} MiB, built in {t_build:.1f} s")
            target = int(0.37 * args.shapes)
            query = rectangle_spectrum(float(aspects[target]), args.k, scale=2.5)
        with Store(path) as db:  # a fresh connection, as a one-shot `shapedna db query`
            t = time.perf_counter()
            db.query(query, top=10, normalization="first", n=args.k)
            print(f"first query of a connection (reads every row): {time.perf_counter() - t:.3f} s")
            for norm in ("first", "slope", "area"):
                times, hits = [], None
                for _ in range(args.repeat):
                    t = time.perf_counter()
                    hits = db.query(query, top=10, normalization=norm, n=args.k)
                    times.append(time.perf_counter() - t)
                assert hits is not None
                found = hits[0][1].spectrum.source == query.source
                print(
                    f"query ({norm:>5}, n = {args.k}, top 10): median {np.median(times):.3f} s, "
                    f"best {min(times):.3f} s over {args.repeat}; nearest is the query's rectangle: {found}"
                )


if __name__ == "__main__":
    main()
