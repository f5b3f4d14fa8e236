"""Batch throughput on two cores: ``shapedna db add FILES --jobs 2`` against LaPy used as a user would.

Run ``python benchmarks/batch.py`` (after ``pip install -e '.[bench]'``), on the idle machine.
The collection is every OFF mesh of 1k–50k vertices among ``../shared/data/meshes`` and, with
``--fetch``, Debian's ``libcgal-demo`` sample meshes (``apt-get download``; ``--cgal DIR`` takes
an unpacked ``data/meshes``), keeping only those LaPy can solve too (no unused vertices, one OFF
reader for both).  P1, k = 50:

* shapedna: one ``shapedna db add FILES --jobs 2 --db NEW.sqlite`` process (spectra stored);
* LaPy: two processes at once, each looping over half of the files (balanced by size) with
  ``Solver(TriaMesh.read_off(f), use_cholmod=True).eigs(k=50)``, one BLAS thread each (the faster
  configuration for two processes on two cores) — and nothing stored; also as installed (OpenBLAS on
  every core in each process), recorded beside it.

The median of ``--repeat`` paired runs is reported, with shapes per second and the per-shape
overhead of shapedna's batch (its wall time minus the sum of its in-worker compute times over two).
"""

from __future__ import annotations

import argparse
import json
import os
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SHARED = Path(os.environ.get("SHAPEDNA_DATA", HERE.parent.parent / "shared" / "data")) / "meshes"

LAPY_LOOP = r"""
import sys
from lapy import TriaMesh, Solver
for f in sys.argv[2:]:
    Solver(TriaMesh.read_off(f), use_cholmod=True).eigs(k=int(sys.argv[1]))
"""


def collection(extra: Path | None, k: int) -> list[Path]:
    """OFF files of 1k–50k vertices that both tools can solve."""
    import numpy as np

    from shapedna.errors import MeshError
    from shapedna.geometry.mesh_files import read_mesh, read_off

    dirs = [SHARED] + ([extra] if extra else [])
    out = []
    for path in sorted(p for d in dirs for p in d.glob("*.off")):
        try:
            pts, faces = read_off(path)
        except ValueError:
            continue
        if not 1000 <= len(pts) <= 50_000 or len(faces) != 1 or faces[0].shape[1] != 3:
            continue
        if len(np.unique(faces[0])) != len(pts):  # LaPy cannot factor a stiffness matrix with empty rows
            continue
        try:  # shapedna refuses what it cannot solve correctly (diplodocus: edges of three triangles after welding)
            read_mesh(path).validate()
        except MeshError as err:
            print(f"left out {path.name}: {err}", file=sys.stderr)
            continue
        if not _lapy_reads(path):
            print(f"left out {path.name}: LaPy's OFF reader refuses it", file=sys.stderr)
            continue
        out.append(path)
    names, unique = set(), []
    for p in out:  # the same mesh in both folders once
        if p.name not in names:
            names.add(p.name)
            unique.append(p)
    return unique


def _lapy_reads(path: Path) -> bool:
    """Whether LaPy's own OFF reader takes the file (it wants the keyword alone on the first line)."""
    import contextlib
    import io

    from lapy import TriaMesh

    try:
        with contextlib.redirect_stdout(io.StringIO()):
            TriaMesh.read_off(str(path))
    except (OSError, ValueError):
        return False
    return True


def halves(files: list[Path]) -> tuple[list[Path], list[Path]]:
    """Two lists of about equal total size (largest first, each to the lighter list)."""
    a, b, sa, sb = [], [], 0, 0
    for f in sorted(files, key=lambda p: p.stat().st_size, reverse=True):
        if sa <= sb:
            a.append(f)
            sa += f.stat().st_size
        else:
            b.append(f)
            sb += f.stat().st_size
    return a, b


def run_shapedna(files: list[Path], k: int, db: Path, estimate_errors: bool = False) -> tuple[float, float]:
    """Wall seconds of one ``db add --jobs 2``, and the sum of the stored compute times.

    ``db add`` estimates errors by default (a P2 solve beside the P1 one, for ``identify``); LaPy computes P1
    only, so the like-for-like run passes ``--no-estimate-errors`` unless ``estimate_errors``.
    """
    db.unlink(missing_ok=True)
    cmd = [
        sys.executable,
        "-m",
        "shapedna",
        "db",
        "add",
        *map(str, files),
        "-k",
        str(k),
        "--jobs",
        "2",
        "--db",
        str(db),
        "--estimate-errors" if estimate_errors else "--no-estimate-errors",
    ]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT timings FROM spectra").fetchall()
    if len(rows) != len(files):
        raise RuntimeError(f"db add stored {len(rows)} of {len(files)} spectra")
    compute = sum(sum(json.loads(t).values()) for (t,) in rows)
    return wall, compute


def run_lapy(files: list[Path], k: int, script: Path, *, one_thread: bool = True) -> float:
    """Wall seconds of two LaPy processes at once, each over half of the files (one BLAS thread each, or as
    installed: OpenBLAS on every core)."""
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    if one_thread:
        env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    t = time.perf_counter()
    procs = [
        subprocess.Popen([sys.executable, str(script), str(k), *map(str, half)], env=env, stdout=subprocess.DEVNULL)
        for half in halves(files)
    ]
    if any(p.wait() != 0 for p in procs):
        raise RuntimeError("a LaPy process failed")
    return time.perf_counter() - t


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-k", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--fetch", action="store_true", help="add Debian's libcgal-demo sample meshes")
    parser.add_argument("--cgal", type=Path, help="an unpacked CGAL data/meshes folder to add")
    parser.add_argument("--out", type=Path, default=HERE / "results" / "batch.json")
    parser.add_argument(
        "--estimate-errors", action="store_true", help="db add as by default, with P2 error estimates (not LaPy's work)"
    )
    args = parser.parse_args(argv)
    load_at_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        extra = args.cgal
        if args.fetch and extra is None:
            sys.path.insert(0, str(HERE))
            from cgal_sweep import fetch

            extra = fetch(work)
        files = collection(extra, args.k)
        print(f"{len(files)} meshes of 1k–50k vertices")
        script = work / "lapy_loop.py"
        script.write_text(LAPY_LOOP)
        ours, lapy, lapy_default, compute = [], [], [], []
        for _ in range(args.repeat):
            wall, comp = run_shapedna(files, args.k, work / "batch.sqlite", args.estimate_errors)
            ours.append(wall)
            compute.append(comp)
            lapy.append(run_lapy(files, args.k, script))
            lapy_default.append(run_lapy(files, args.k, script, one_thread=False))
    t_ours, t_lapy = statistics.median(ours), statistics.median(lapy)
    overhead = (t_ours - statistics.median(compute) / 2) / len(files)
    print(f"shapedna db add --jobs 2: {t_ours:.2f} s ({len(files) / t_ours:.2f} shapes/s)")
    print(f"LaPy, two processes:      {t_lapy:.2f} s ({len(files) / t_lapy:.2f} shapes/s)")
    t_default = statistics.median(lapy_default)
    print(f"LaPy as installed (BLAS on every core), two processes: {t_default:.2f} s")
    paired = [a / b for a, b in zip(ours, lapy, strict=True)]
    print(
        f"time shapedna / LaPy: {t_ours / t_lapy:.2f} (paired {min(paired):.2f}–{max(paired):.2f}); "
        f"against LaPy as installed {t_ours / t_default:.2f}"
    )
    print(
        f"throughput shapedna / LaPy: {t_lapy / t_ours:.2f}×; shapedna's per-shape overhead ≈ {1e3 * overhead:.0f} ms"
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            {
                "date": time.strftime("%Y-%m-%d %H:%M"),
                "k": args.k,
                "files": [f.name for f in files],
                "shapedna_s": ours,
                "lapy_s": lapy,
                "lapy_default_threads_s": lapy_default,
                "load_average_1_5_15_min_at_start": load_at_start,
                "compute_s": compute,
                "overhead_per_shape_s": overhead,
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
