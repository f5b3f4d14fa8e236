"""Small meshes (≤ 5k vertices): shapedna against LaPy where start-up and per-call overhead dominate.

Run ``python benchmarks/small_meshes.py`` (after ``pip install -e '.[bench]'``).  Two sections,
each run on the idle machine and again while one other process spins a core (``--busy`` only the
latter, ``--idle`` only the former):

1. **In one process** (the notebook loop): ``compute_spectrum((points, cells), k=50)`` on each
   of the small real meshes of ``../shared/data/meshes`` against LaPy's
   ``Solver(TriaMesh(points, cells), use_cholmod=True).eigs(k=50)`` on the same arrays (unused
   vertices removed, so that LaPy's Cholesky factorization exists).  LaPy runs with the default
   BLAS threads and under ``threadpool_limits(1)``; its faster configuration counts.  The loop is
   repeated; the median of the repeats counts.
2. **Whole process**: ``shapedna spectrum MESH -k 50`` against a LaPy script (its own OFF reader;
   ``use_cholmod=True``, i.e. scikit-sparse's CHOLMOD where it is installed, else SciPy's SuperLU), each
   in a fresh process, the median of ``--repeat`` paired runs.  LaPy runs as installed
   (its OpenBLAS on every core) and with ``OPENBLAS_NUM_THREADS=1``; the faster counts, and both ratios
   are recorded.

The eigenvalues of both in-process loops are compared (same arrays, same P1 discretization).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SHARED = Path(os.environ.get("SHAPEDNA_DATA", HERE.parent.parent / "shared" / "data")) / "meshes"
SMALL = ["femur.off", "knot1.off", "cow.off", "elephant-with-holes.off", "hand.off", "sphere966.off", "cylinder.off"]

LAPY_SCRIPT = r"""
import sys
import numpy as np
from lapy import TriaMesh, Solver
ev, _ = Solver(TriaMesh.read_off(sys.argv[1]), use_cholmod=True).eigs(k=int(sys.argv[2]))
np.save(sys.argv[3], ev)
"""


@contextlib.contextmanager
def spinning(on: bool) -> Iterator[None]:
    """One other process spinning a core while the block runs (``on``)."""
    if not on:
        yield
        return
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.5)
        yield
    finally:
        proc.kill()
        proc.wait()


def load_arrays(k: int) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The small meshes as (name, points, cells), unused vertices removed; those with more than 3k + 1 vertices."""
    from shapedna.geometry import load_shape

    out = []
    for name in SMALL:
        path = SHARED / name
        if not path.exists():
            continue
        pts, cells = load_shape(path).stacked_mesh()
        used, inv = np.unique(cells, return_inverse=True)
        if len(used) > 3 * k + 1:
            out.append((name, np.asarray(pts, dtype=float)[used], inv.reshape(cells.shape)))
    return out


def in_process(arrays, k: int, repeat: int) -> dict:
    """Median seconds of one loop over all meshes, for shapedna and LaPy's two configurations."""
    from lapy import Solver, TriaMesh
    from threadpoolctl import threadpool_limits

    from shapedna import compute_spectrum

    def ours() -> list[np.ndarray]:
        return [compute_spectrum((p, c), k=k).eigenvalues for _, p, c in arrays]

    def lapy_default() -> list[np.ndarray]:
        return [Solver(TriaMesh(p, c), use_cholmod=True).eigs(k=k)[0] for _, p, c in arrays]

    def lapy_one() -> list[np.ndarray]:
        with threadpool_limits(1):
            return lapy_default()

    times: dict[str, list[float]] = {"shapedna": [], "lapy default threads": [], "lapy 1 BLAS thread": []}
    results = {}
    ours(), lapy_default()  # warm-up: imports, first-call costs
    for _ in range(repeat):
        for label, fn in (("shapedna", ours), ("lapy default threads", lapy_default), ("lapy 1 BLAS thread", lapy_one)):
            t = time.perf_counter()
            results[label] = fn()
            times[label].append(time.perf_counter() - t)
    diff = max(
        float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-3 * b[-1])))
        for a, b in zip(results["shapedna"], results["lapy default threads"], strict=True)
    )
    med = {label: statistics.median(ts) for label, ts in times.items()}
    best = min(("lapy default threads", "lapy 1 BLAS thread"), key=med.get)
    paired = [ours / theirs for ours, theirs in zip(times["shapedna"], times[best], strict=True)]
    return {
        "median": med,
        "min_max": {label: [min(ts), max(ts)] for label, ts in times.items()},
        "lapy_best": best,
        "ratio": med["shapedna"] / med[best],
        "ratio_by_config": {label: med["shapedna"] / med[label] for label in times if label != "shapedna"},
        "paired_ratio_min_max": [min(paired), max(paired)],
        "max_rel_diff": diff,
    }


def whole_process(paths: list[Path], k: int, repeat: int, work: Path) -> list[dict]:
    """Paired whole-process runs, shapedna then LaPy (both configurations), the median of each."""
    script = work / "lapy_small.py"
    script.write_text(LAPY_SCRIPT)
    rows = []
    for path in paths:
        t_ours, t_lapy = [], {"default threads": [], "1 BLAS thread": []}
        for _ in range(repeat):
            cmd = [sys.executable, "-m", "shapedna", "spectrum", str(path), "-k", str(k), "-o", str(work / "o.json")]
            t = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            t_ours.append(time.perf_counter() - t)
            for label, env in (("default threads", {}), ("1 BLAS thread", {"OPENBLAS_NUM_THREADS": "1"})):
                t = time.perf_counter()
                subprocess.run(
                    [sys.executable, str(script), str(path), str(k), str(work / "l.npy")],
                    check=True,
                    capture_output=True,
                    env={**os.environ, **env},
                )
                t_lapy[label].append(time.perf_counter() - t)
        med = {label: statistics.median(ts) for label, ts in t_lapy.items()}
        best = min(med, key=med.get)
        ours = statistics.median(t_ours)
        paired = [a / b for a, b in zip(t_ours, t_lapy[best], strict=True)]
        rows.append(
            {
                "mesh": path.name,
                "shapedna": ours,
                "shapedna_min_max": [min(t_ours), max(t_ours)],
                "lapy": med[best],
                "lapy_min_max": [min(t_lapy[best]), max(t_lapy[best])],
                "lapy_config": best,
                "ratio": ours / med[best],
                "paired_ratio_min_max": [min(paired), max(paired)],
                "lapy_by_config": med,
                "ratio_by_config": {label: ours / secs for label, secs in med.items()},
            }
        )
    return rows


def bytecode() -> bool:
    """Compile shapedna's modules to bytecode first, as ``pip install`` does for an installed package.

    An editable install under ``PYTHONDONTWRITEBYTECODE=1`` (set on these machines) never
    writes ``.pyc`` files, so every process would compile ~150 modules (≈100 ms) that an
    installed wheel — and LaPy, compiled by pip — loads as bytecode.  Returns whether it compiled.
    """
    import compileall

    import shapedna

    return bool(compileall.compile_dir(str(Path(shapedna.__file__).parent), quiet=1, force=False))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-k", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=5)
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--busy", action="store_true", help="only with one other process spinning a core")
    group.add_argument("--idle", action="store_true", help="only without it")
    parser.add_argument("--out", type=Path, default=HERE / "results" / "small_meshes.json")
    args = parser.parse_args(argv)
    load_at_start = os.getloadavg()
    compiled = bytecode()
    arrays = load_arrays(args.k)
    print(f"{len(arrays)} meshes: " + ", ".join(f"{n} ({len(p)} vertices)" for n, p, _ in arrays))
    report = {}
    loads = [False] if args.idle else [True] if args.busy else [False, True]
    with tempfile.TemporaryDirectory() as tmp:
        for busy in loads:
            label = "one core busy" if busy else "idle"
            with spinning(busy):
                loop = in_process(arrays, args.k, args.repeat)
                procs = whole_process([SHARED / n for n, _, _ in arrays[:3]], args.k, args.repeat, Path(tmp))
            report[label] = {"in_process": loop, "whole_process": procs}
            med = loop["median"]
            print(f"\n[{label}] in one process, {len(arrays)} meshes per loop (median of {args.repeat}):")
            for name, secs in med.items():
                print(f"  {name:22s} {secs:6.3f} s")
            lo, hi = loop["paired_ratio_min_max"]
            print(
                f"  shapedna / LaPy best ({loop['lapy_best']}): {loop['ratio']:.2f} (paired {lo:.2f}–{hi:.2f}); "
                f"max rel. eigenvalue difference {loop['max_rel_diff']:.1e}"
            )
            print(f"[{label}] whole process (median of {args.repeat}):")
            for row in procs:
                lo, hi = row["paired_ratio_min_max"]
                other = ", ".join(f"{label} {r:.2f}" for label, r in row["ratio_by_config"].items())
                print(
                    f"  {row['mesh']:26s} shapedna {row['shapedna']:.2f} s  LaPy {row['lapy']:.2f} s "
                    f"({row['lapy_config']})  ratio {row['ratio']:.2f} (paired {lo:.2f}–{hi:.2f}; {other})"
                )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    head = {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "k": args.k,
        "bytecode_compiled_first": compiled,
        "load_average_1_5_15_min_at_start": load_at_start,
    }
    args.out.write_text(json.dumps({**head, **report}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
