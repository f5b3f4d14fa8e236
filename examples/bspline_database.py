"""The paper's database experiment: 1000 random B-spline patches, each identified by its re-meshed copy.

Every patch (3×3 to 6×6 control points, :func:`shapedna.geometry.parametric.nurbs.random_bspline_patch`)
enters the database with its spectrum on the surface-sensitive lattice of edge length
h = side/6.  The query is the same surface in another representation and on another, coarser
mesh: two knots inserted (a different control net, and lattice rows along the new knot lines),
a random rotation and scaling of the control net, and h = side/5.  A query is identified when the nearest
database entry is its own patch.  The script reports the distances of the copies and the
distribution of distances between different patches (the paper: copies closer than 0.02; of the
~500,000 pairs only 300 closer than 0.3, none closer than 0.15) for the paper's fingerprint
(first 11 eigenvalues divided by the first one, Euclidean distance) and for longer ones.

    python examples/bspline_database.py            # 1000 patches, ~2 min on 2 idle cores (P3)
    python examples/bspline_database.py --quick    # 30 patches
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from shapedna import compute_spectrum
from shapedna.fingerprint.distance import distance_matrix
from shapedna.fingerprint.normalize import fingerprint
from shapedna.geometry.parametric.nurbs import BSplineSurface, random_bspline_patch
from shapedna.solve import Spectrum

FIGURES = Path(__file__).resolve().parent / "figures"

#: element degree and meshes: surface lattices of edge h = longest side / divisions
DEGREE = 3
DB_DIVISIONS = 6
QUERY_DIVISIONS = 5
K = 50


@dataclass(frozen=True)
class Setting:
    """A fingerprint recipe: normalization, length, reweighting and distance."""

    label: str
    normalization: str
    n: int
    reweight: bool = False
    distance: str = "euclidean"


SETTINGS = (
    Setting("paper: λ/λ1, n=11, Euclidean", "first", 11),
    Setting("λ/slope, n=11, Euclidean", "slope", 11),
    Setting("λ/λ1, n=50, Euclidean", "first", 50),
    Setting("λ/slope, n=50, Euclidean", "slope", 50),
    Setting("λ·A/i, n=50, Euclidean", "area", 50, reweight=True),
    Setting("λ·A, n=50, WESD", "area", 50, distance="wesd"),
)
OURS = 5  # the recommended long fingerprint: best separation of the n = 50 recipes (see the README)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation (QR of a Gaussian matrix, signs fixed, det +1)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def patch_and_query(seed: int, i: int) -> tuple[BSplineSurface, BSplineSurface]:
    """Patch ``i`` of the database and its disguised copy (two knots inserted, rotated, scaled)."""
    rng = np.random.default_rng([seed, i])
    patch = random_bspline_patch(rng)
    copy = patch.insert_knot(float(rng.uniform(0.2, 0.8)), 0).insert_knot(float(rng.uniform(0.2, 0.8)), 1)
    scale = float(rng.uniform(0.5, 2.0))
    copy = copy.transformed(scale * random_rotation(rng), rng.uniform(-5, 5, 3))
    return patch, copy


BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _init_worker() -> None:
    """Two processes on two cores: one BLAS thread each.

    The environment variables (set before the workers start) reach every BLAS
    library when it loads — also SciPy's own OpenBLAS, which loads only when
    ``scipy.linalg`` is first used, after any ``threadpool_limits`` call here
    could see it. Oversubscribed BLAS threads made the run 5× slower.
    """
    for var in BLAS_THREAD_VARIABLES:
        os.environ[var] = "1"


def spectra_of(task: tuple[int, int, str, int]) -> tuple[Spectrum, Spectrum]:
    """Database and query spectra of patch ``i`` with elements of degree ``degree``."""
    seed, i, bc, degree = task
    patch, copy = patch_and_query(seed, i)
    db = compute_spectrum(patch.to_surface(h=max(patch.side_lengths()) / DB_DIVISIONS), k=K, degree=degree, bc=bc)
    h = max(copy.side_lengths()) / QUERY_DIVISIONS
    query = compute_spectrum(copy.to_surface(h=h), k=K, degree=degree, bc=bc)
    return db, query


def chunked_distances(a: list, b: list, method: str, rows: int = 100) -> np.ndarray:
    """``distance_matrix(a, b)`` in blocks of rows (the WESD keeps an (m, k, n) array)."""
    return np.vstack([distance_matrix(a[i : i + rows], b, method=method) for i in range(0, len(a), rows)])


@dataclass(frozen=True)
class Result:
    setting: Setting
    own: np.ndarray  # distance of each query to its own patch
    pairs: np.ndarray  # distances between different database patches (upper triangle)
    identified: int  # queries whose nearest database entry is their own patch
    margin: float  # min over queries of (nearest other patch) / (own patch)


def evaluate(setting: Setting, db: list[Spectrum], queries: list[Spectrum]) -> Result:
    """Distances and identification for one fingerprint recipe."""

    def fp(s: Spectrum):
        return fingerprint(s, normalization=setting.normalization, n=setting.n, reweight=setting.reweight)

    a, b = [fp(s) for s in db], [fp(s) for s in queries]
    dq = chunked_distances(b, a, setting.distance)  # (queries, database)
    own = np.diag(dq).copy()
    others = dq + np.diag(np.full(len(own), np.inf))
    identified = int(np.sum(np.argmin(dq, axis=1) == np.arange(len(own))))
    dd = chunked_distances(a, a, setting.distance)
    pairs = dd[np.triu_indices(len(a), 1)]
    return Result(setting, own, pairs, identified, float(np.min(others.min(axis=1) / own)))


def plot_histograms(results: list[Result], path: Path) -> Path:
    """Histograms of the distances between different patches and of the copies, per setting."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(5.2 * len(results), 3.4))
    for ax, r in zip(np.atleast_1d(axes), results, strict=True):
        lo = np.log10(max(min(r.own.min(), r.pairs.min()), 1e-12))
        hi = np.log10(max(r.own.max(), r.pairs.max()))
        bins = np.logspace(np.floor(lo * 4) / 4, np.ceil(hi * 4) / 4, 50)
        ax.hist(r.pairs, bins=bins, color="tab:blue", alpha=0.75, label=f"different patches ({len(r.pairs):,} pairs)")
        ax.hist(r.own, bins=bins, color="tab:red", alpha=0.85, label=f"re-meshed copies ({len(r.own)})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("fingerprint distance")
        ax.set_ylabel("count")
        ax.set_title(r.setting.label, fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--patches", type=int, default=1000, help="database size (default 1000)")
    parser.add_argument("--quick", action="store_true", help="30 patches")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="processes (at most 2)")
    parser.add_argument("--bc", default="dirichlet", choices=("dirichlet", "neumann"))
    parser.add_argument("--degree", type=int, default=DEGREE, help=f"element degree (default {DEGREE})")
    parser.add_argument("--seed", type=int, default=2005)
    parser.add_argument("--out", type=Path, default=FIGURES, help="directory for the figure")
    args = parser.parse_args(argv)
    n = 30 if args.quick else args.patches
    workers = max(1, min(2, args.workers))
    args.out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    tasks = [(args.seed, i, args.bc, args.degree) for i in range(n)]
    if workers > 1:
        saved = {v: os.environ.get(v) for v in BLAS_THREAD_VARIABLES}
        _init_worker()  # the spawned workers inherit the environment
        try:
            with get_context("spawn").Pool(workers) as pool:
                pairs = pool.map(spectra_of, tasks, chunksize=8)
        finally:
            for var, value in saved.items():
                if value is None:
                    os.environ.pop(var, None)
                else:
                    os.environ[var] = value
    else:
        pairs = [spectra_of(t) for t in tasks]
    t_spectra = time.perf_counter() - t0
    db, queries = [p[0] for p in pairs], [p[1] for p in pairs]
    sizes = [p.control_points.shape[:2] for p, _ in (patch_and_query(args.seed, i) for i in range(n))]
    print(f"{n} random B-spline patches ({min(sizes)} to {max(sizes)} control points), {args.bc} boundary")
    dofs_db, dofs_q = np.mean([s.n_dofs for s in db]), np.mean([s.n_dofs for s in queries])
    print(f"database: P{args.degree} on the surface lattice h = side/{DB_DIVISIONS}, {dofs_db:.0f} DOFs on average")
    print(
        f"query: 2 knots inserted, rotated, scaled, P{args.degree} on the surface lattice "
        f"h = side/{QUERY_DIVISIONS}, {dofs_q:.0f} DOFs on average"
    )
    print(
        f"{2 * n} spectra (k = {K}) in {t_spectra:.1f} s with {workers} worker(s), "
        f"{workers * t_spectra / (2 * n):.3f} s per spectrum and worker"
    )

    results = [evaluate(s, db, queries) for s in SETTINGS]
    print()
    header = (
        f"{'fingerprint':32} {'identified':>11} {'copy max':>9} {'copy med':>9} {'pair min':>9} "
        f"{'ratio':>7} {'margin':>7} {'pairs<0.3':>10} {'pairs<0.15':>10}"
    )
    print(header)
    print("-" * len(header))
    for r in results:
        print(
            f"{r.setting.label:32} {r.identified:>5}/{len(r.own):<5} {r.own.max():9.3g} {np.median(r.own):9.3g} "
            f"{r.pairs.min():9.3g} {r.pairs.min() / r.own.max():7.2f} {r.margin:7.2f} "
            f"{np.sum(r.pairs < 0.3):10d} {np.sum(r.pairs < 0.15):10d}"
        )
    print("ratio = closest pair of different patches / farthest copy (> 1: every copy closer than any other patch)")
    print("margin = min over queries of (distance to the nearest other patch) / (distance to its own patch)")
    print("(the WESD has another scale: its values are ~1e-4, so the 0.3 / 0.15 counts do not apply to it)")
    print("paper (n=11, 1000 patches): every patch identified, copies < 0.02, 300 of ~500,000 pairs < 0.3, none < 0.15")
    fig = plot_histograms([results[0], results[OURS]], args.out / "bspline_database.png")
    print(f"\nfigure: {fig}")
    print(f"total {time.perf_counter() - t0:.1f} s")
    return {"results": results, "seconds": t_spectra, "n": n}


if __name__ == "__main__":
    main()
