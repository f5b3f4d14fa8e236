"""The factorization backends side by side: factorize ``A − σB`` and solve one 8-column block, in one process.

    python benchmarks/factorization.py [--runs 5] [--sizes 10k,164k,1M,36k-tet,104k-tet] [--out FILE.md]

P1 matrices of icospheres (10,242 and 163,842 vertices), the 1,000,000-vertex bumpy torus of
``benchmarks/million.py``, and tetrahedral cubes of 35,937 and 103,823 vertices, shifted as the
solver shifts them (:func:`shapedna.solve.eigen.default_shift`).  Every installed backend among
``cholmod`` (system SuiteSparse), ``cholmod-wheel`` (cvxopt's wheel) and ``cholespy`` runs in turn, run by
run (alternating, so that the machine's drift falls on all alike); the median and the spread of each
are reported with one BLAS thread, and the block solve also split over two threads (``cholmod-wheel``:
its ctypes calls release the GIL).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from threadpoolctl import threadpool_limits  # noqa: E402

from million import bumpy_torus  # noqa: E402
from shapedna.fem.discretize import discretize  # noqa: E402
from shapedna.geometry import TriangleMesh  # noqa: E402
from shapedna.geometry.catalog import shape_from_spec  # noqa: E402
from shapedna.solve.backends import available_backends, factorize  # noqa: E402
from shapedna.solve.eigen import default_shift  # noqa: E402

SIZES = {
    "10k": lambda: shape_from_spec("icosphere:resolution=5"),
    "164k": lambda: shape_from_spec("icosphere:resolution=7"),
    "1M": lambda: TriangleMesh(*bumpy_torus(1000)),
    "36k-tet": lambda: shape_from_spec("cube:resolution=32"),
    "104k-tet": lambda: shape_from_spec("cube:resolution=46"),
}


def two_threads(solve, block: np.ndarray) -> np.ndarray:
    """The block's two halves of columns solved in two threads."""
    half = block.shape[1] // 2
    out: list[np.ndarray | None] = [None, None]

    def run(i: int, cols: np.ndarray) -> None:
        out[i] = solve(cols)

    threads = [
        threading.Thread(target=run, args=(0, block[:, :half])),
        threading.Thread(target=run, args=(1, block[:, half:])),
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return np.hstack(out)


def fmt(times: list[float]) -> str:
    return f"{statistics.median(times):.3g} s ({min(times):.3g}–{max(times):.3g})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--sizes", default=",".join(SIZES))
    ap.add_argument("--out", type=Path, default=HERE / "results" / "factorization.md")
    args = ap.parse_args()
    backends = [b for b in ("cholmod", "cholmod-wheel", "cholespy") if b in available_backends()]
    lines = [
        f"# Factorization backends ({time.strftime('%Y-%m-%d')}, {platform.node()}, {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.2f} at the start; one BLAS thread; {args.runs} runs each, alternating)",
        "",
        "| matrix | n | backend | factorize | one 8-column solve | the same in 2 threads |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    rng = np.random.default_rng(0)
    for name in args.sizes.split(","):
        shape = SIZES[name]()
        a, b, _ = discretize(shape, 1)
        shifted = (a - default_shift(a, b) * b).tocsr()
        n = shifted.shape[0]
        block = rng.standard_normal((n, 8))
        fac_t = {x: [] for x in backends}
        sol_t = {x: [] for x in backends}
        two_t = {x: [] for x in backends}
        ref = None
        with threadpool_limits(1):
            for _ in range(args.runs):
                for backend in backends:
                    t = time.perf_counter()
                    fac = factorize(shifted, backend, dim=shape.dim)
                    fac_t[backend].append(time.perf_counter() - t)
                    t = time.perf_counter()
                    x = fac.solve(block)
                    sol_t[backend].append(time.perf_counter() - t)
                    t = time.perf_counter()
                    y = two_threads(fac.solve, block)
                    two_t[backend].append(time.perf_counter() - t)
                    ref = x if ref is None else ref
                    assert (
                        np.abs(x - ref).max() <= 1e-8 * np.abs(ref).max()
                        and np.abs(y - x).max() <= 1e-8 * np.abs(x).max()
                    )
                    del fac
        for backend in backends:
            times = " | ".join(fmt(t[backend]) for t in (fac_t, sol_t, two_t))
            row = f"| {name} | {n:,} | {backend} | {times} |"
            lines.append(row)
            print(row, flush=True)
    lines.append("")
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
