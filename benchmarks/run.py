"""Benchmark shapedna against LaPy, in the same run, on the same meshes.

Run ``python benchmarks/run.py`` (after ``pip install -e '.[bench]'``).  Sections:

1. **P1 end to end** (process start, load, assemble, solve; k = 50): the
   ``shapedna spectrum`` command against a LaPy script, each in a fresh
   process, on icospheres of 10k–164k vertices and the real meshes of
   ``../shared/data/meshes``.  LaPy runs with cholespy (``use_cholmod=True``)
   both with the default BLAS threads and with one, and its faster time
   counts.  Agreement: the largest relative eigenvalue difference.
2. **Sphere accuracy**: error against l(l+1) for P1/P2/P3 on icospheres and
   the time of each solve (in process).

Results are printed and written to ``benchmarks/results/`` (Markdown and JSON).

``--section solids`` runs only the solids section (written to ``results/solids.md``/``.json``):
P1 on the same tetrahedral meshes (unit cube, straight-sided ball) against LaPy's
``Solver(TetMesh)``, and P2/P3 time to accuracy of λ1 on the exact (mapped) unit ball.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SHARED = Path(os.environ.get("SHAPEDNA_DATA", ROOT.parent / "shared" / "data")) / "meshes"
REAL_MESHES = [
    "bunny00.off",
    "armadillo.off",
    "fandisk.off",
    "femur.off",
    "knot1.off",
    "cow.off",
    "elephant-with-holes.off",
]

LAPY_SCRIPT = r"""
import sys, time, json
t0 = time.perf_counter()
import numpy as np
from lapy import TriaMesh, Solver
t1 = time.perf_counter()
mesh = TriaMesh.read_off(sys.argv[1])
t2 = time.perf_counter()
solver = Solver(mesh, use_cholmod=True)
t3 = time.perf_counter()
ev, _ = solver.eigs(k=int(sys.argv[2]))
t4 = time.perf_counter()
np.save(sys.argv[3], ev)
print(json.dumps({"import": t1 - t0, "load": t2 - t1, "assemble": t3 - t2, "solve": t4 - t3}))
"""


def run(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, str]:
    t = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **(env or {})}, check=False)
    dt = time.perf_counter() - t
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {out.stderr.strip()[-500:]}")
    return dt, out.stdout


def time_shapedna(path: Path, k: int, repeat: int, work: Path) -> dict:
    out = work / (path.stem + ".json")
    times = []
    for _ in range(repeat):
        dt, _ = run([sys.executable, "-m", "shapedna", "spectrum", str(path), "-k", str(k), "-o", str(out)])
        times.append(dt)
    data = json.loads(out.read_text())
    return {
        "wall": statistics.median(times),
        "all": times,
        "eigenvalues": data["eigenvalues"],
        "phases": data["timings"],
        "n_dofs": data["n_dofs"],
    }


def time_lapy(path: Path, k: int, repeat: int, work: Path) -> dict:
    script = work / "lapy_run.py"
    script.write_text(LAPY_SCRIPT)
    npy = work / (path.stem + "_lapy.npy")
    best = None
    for label, env in (
        ("default threads", {}),
        ("1 BLAS thread", {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}),
    ):
        times, phases = [], None
        for _ in range(repeat):
            dt, stdout = run([sys.executable, str(script), str(path), str(k), str(npy)], env)
            times.append(dt)
            phases = json.loads(stdout.strip().splitlines()[-1])
        rec = {
            "wall": statistics.median(times),
            "all": times,
            "config": label,
            "phases": phases,
            "eigenvalues": np.load(npy).tolist(),
        }
        if best is None or rec["wall"] < best["wall"]:
            best = rec
    return best


def agreement(a: list[float], b: list[float]) -> float:
    """Largest relative difference; zero eigenvalues are compared on the scale of λ_k / 1000."""
    a, b = np.asarray(a), np.asarray(b)
    scale = np.maximum(np.abs(b), 1e-3 * np.abs(b[-1]))
    return float(np.max(np.abs(a - b) / scale))


def lapy_same_input(path: Path, k: int) -> list[float]:
    """LaPy's P1 eigenvalues on shapedna's float64 copy of the mesh (LaPy's OFF reader rounds to float32)."""
    from lapy import Solver, TriaMesh

    from shapedna import read_mesh

    mesh = read_mesh(path)
    # without the vertices that welding left unused (LaPy cannot factor a stiffness matrix with empty rows)
    used, cells = np.unique(np.asarray(mesh.cells), return_inverse=True)
    points = np.asarray(mesh.points)[used]
    ev, _ = Solver(TriaMesh(points, cells.reshape(-1, 3)), use_cholmod=True).eigs(k=k)
    return ev.tolist()


def section_p1(args, work: Path) -> list[dict]:
    from shapedna.geometry.mesh_files import write_off
    from shapedna.geometry.meshing.polyhedra import icosphere

    cases: list[tuple[str, Path]] = []
    for level in args.levels:
        mesh = icosphere(resolution=level)
        cases.append((f"icosphere-{mesh.n_points}", write_off(mesh, work / f"ico{level}.off")))
    if SHARED.is_dir():
        cases += [(name, SHARED / name) for name in REAL_MESHES if (SHARED / name).is_file()]
    rows = []
    for name, path in cases:
        s = time_shapedna(path, args.k, args.repeat, work)
        lp = time_lapy(path, args.k, args.repeat, work)
        row = {
            "mesh": name,
            "n_vertices": s["n_dofs"],
            "shapedna_s": s["wall"],
            "lapy_s": lp["wall"],
            "lapy_config": lp["config"],
            "speedup": lp["wall"] / s["wall"],
            "agreement": agreement(s["eigenvalues"], lapy_same_input(path, args.k)),
            "agreement_lapy_reader": agreement(s["eigenvalues"], lp["eigenvalues"]),
            "shapedna_phases": s["phases"],
            "lapy_phases": lp["phases"],
        }
        rows.append(row)
        print(
            f"{name:<26} {row['n_vertices']:>7}  shapedna {s['wall']:7.2f} s  lapy {lp['wall']:7.2f} s "
            f"({lp['config']})  x{row['speedup']:.2f}  agree {row['agreement']:.1e}",
            flush=True,
        )
    return rows


def section_sphere(args) -> list[dict]:
    from shapedna import compute_spectrum
    from shapedna.geometry.known_spectra import sphere_eigenvalues

    exact = sphere_eigenvalues(args.k)
    rows = []
    for degree, levels in ((1, (3, 4, 5, 6)), (2, (2, 3, 4, 5)), (3, (2, 3, 4))):
        for level in levels:
            if args.quick and level > 5:
                continue
            t = time.perf_counter()
            spec = compute_spectrum("icosphere", k=args.k, degree=degree, resolution=level)
            dt = time.perf_counter() - t
            err = float(np.max(np.abs(spec.eigenvalues[1:] - exact[1:]) / exact[1:]))
            rows.append({"degree": degree, "level": level, "n_dofs": spec.n_dofs, "time_s": dt, "max_rel_error": err})
            print(
                f"sphere P{degree} level {level}: {spec.n_dofs:>7} dofs  {dt:6.2f} s  max rel error {err:.2e}",
                flush=True,
            )
    return rows


def _mean_error(lam: np.ndarray, exact: np.ndarray) -> float:
    return float(np.mean(np.abs(lam[1:] - exact[1:]) / exact[1:]))


def section_time_to_accuracy(args) -> dict:
    """Time to a mean relative error of 1e-4 over λ2..λ100 of the unit sphere: LaPy P1 vs shapedna exact."""
    from lapy import Solver, TriaMesh

    from shapedna import compute_spectrum
    from shapedna.geometry.known_spectra import sphere_eigenvalues
    from shapedna.geometry.meshing.polyhedra import icosphere

    k, target = 100, 1e-4
    exact = sphere_eigenvalues(k)
    rows: list[dict] = []
    for level in (4, 5, 6, 7):
        mesh = icosphere(resolution=level)
        t = time.perf_counter()
        ev, _ = Solver(TriaMesh(np.array(mesh.points), np.array(mesh.cells)), use_cholmod=True).eigs(k=k)
        dt = time.perf_counter() - t
        rows.append(
            {"method": "LaPy P1 icosphere", "size": mesh.n_points, "time_s": dt, "mean_error": _mean_error(ev, exact)}
        )
        print(f"LaPy P1 icosphere {mesh.n_points:>7}: {dt:7.2f} s  mean error {rows[-1]['mean_error']:.2e}", flush=True)
    for degree, resolutions in (
        (1, (8, 16, 32)),
        (2, (4, 8, 12, 16)),
        (3, (4, 6, 8, 12)),
        (4, (4, 6, 8, 12, 16, 24, 32)),
    ):
        for n in resolutions:
            t = time.perf_counter()
            spec = compute_spectrum("sphere", k=k, degree=degree, resolution=n)
            dt = time.perf_counter() - t
            rows.append(
                {
                    "method": f"shapedna P{degree} exact sphere",
                    "size": spec.n_dofs,
                    "time_s": dt,
                    "mean_error": _mean_error(spec.eigenvalues, exact),
                }
            )
            err = rows[-1]["mean_error"]
            print(f"shapedna P{degree} exact sphere {spec.n_dofs:>7}: {dt:7.2f} s  mean error {err:.2e}", flush=True)
            if dt > 60 or rows[-1]["mean_error"] < 1e-11:
                break

    def first(prefix: str) -> dict | None:
        hits = [r for r in rows if r["method"].startswith(prefix) and r["mean_error"] <= target]
        return min(hits, key=lambda r: r["time_s"]) if hits else None

    lapy_hit, ours_hit = first("LaPy"), first("shapedna")
    best60 = min(
        (r for r in rows if r["method"].startswith("shapedna") and r["time_s"] <= 60), key=lambda r: r["mean_error"]
    )
    return {
        "rows": rows,
        "target": target,
        "lapy": lapy_hit,
        "shapedna": ours_hit,
        "best_within_60s": best60,
        "lapy_best": min((r for r in rows if r["method"].startswith("LaPy")), key=lambda r: r["mean_error"]),
    }


def write_report(p1: list[dict], sphere: list[dict], args, path: Path, tta: dict | None = None) -> None:
    lines = [
        f"# shapedna vs LaPy — {time.strftime('%Y-%m-%d %H:%M')}",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}. k = {args.k}, "
        f"median of {args.repeat} runs, each in a fresh process (wall time includes start-up and imports).",
        "",
        "## P1 end to end (load + assemble + solve)",
        "",
        "| mesh | vertices | shapedna s | LaPy s (best config) | speed-up | max rel. diff | diff, LaPy's reader "
        "| shapedna phases (s) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in p1:
        ph = ", ".join(f"{k} {v:.2f}" for k, v in r["shapedna_phases"].items())
        lines.append(
            f"| {r['mesh']} | {r['n_vertices']} | {r['shapedna_s']:.2f} | {r['lapy_s']:.2f} ({r['lapy_config']}) "
            f"| {r['speedup']:.2f} | {r['agreement']:.1e} | {r['agreement_lapy_reader']:.1e} | {ph} |"
        )
    if p1:
        total = {key: sum(r["shapedna_phases"].get(key, 0.0) for r in p1) for key in p1[0]["shapedna_phases"]}
        lines += [
            "",
            "Where shapedna's time goes, summed over all meshes (s): "
            + ", ".join(f"{key} {val:.2f}" for key, val in total.items())
            + f"; process start-up and imports make up the rest of the {sum(r['shapedna_s'] for r in p1):.2f} s.",
            "'max rel. diff' compares with LaPy on the same float64 vertices; LaPy's own OFF reader rounds "
            "coordinates to float32, which alone moves eigenvalues by ~1e-5 (last-but-one column).",
        ]
    lines += [
        "",
        "## Sphere: error against l(l+1) (first k eigenvalues, polyhedral icospheres)",
        "",
        "| degree | level | DOFs | time s | max rel. error |",
        "| ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in sphere:
        lines.append(f"| {r['degree']} | {r['level']} | {r['n_dofs']} | {r['time_s']:.2f} | {r['max_rel_error']:.2e} |")
    if tta:
        lines += [
            "",
            f"## Time to accuracy: mean relative error ≤ {tta['target']:g} over λ2..λ100 of the unit sphere",
            "",
            "| method | DOFs / vertices | time s | mean rel. error |",
            "| --- | ---: | ---: | ---: |",
        ]
        for r in tta["rows"]:
            lines.append(f"| {r['method']} | {r['size']} | {r['time_s']:.2f} | {r['mean_error']:.2e} |")
        ours, lp = tta["shapedna"], tta["lapy"]
        lines.append("")
        if ours and lp:
            lines.append(
                f"shapedna reaches it in {ours['time_s']:.2f} s ({ours['method']}), LaPy in {lp['time_s']:.2f} s: "
                f"×{lp['time_s'] / ours['time_s']:.0f}."
            )
        elif ours:
            b = tta["lapy_best"]
            lines.append(
                f"shapedna reaches it in {ours['time_s']:.2f} s ({ours['method']}, {ours['size']} DOFs); LaPy does "
                f"not reach it on the meshes tried (best {b['mean_error']:.2e} with {b['size']} vertices in "
                f"{b['time_s']:.1f} s, i.e. more than ×{b['time_s'] / ours['time_s']:.0f} slower for a worse result)."
            )
        b60 = tta["best_within_60s"]
        lines.append(
            f"Smallest error shapedna reached within 60 s: {b60['mean_error']:.1e} ({b60['method']}, "
            f"{b60['size']} DOFs, {b60['time_s']:.1f} s)."
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    path.with_suffix(".json").write_text(json.dumps({"p1": p1, "sphere": sphere, "time_to_accuracy": tta}, indent=1))


def section_solids(args) -> dict:
    """P1 against LaPy's TetMesh solver on the same tet meshes; P1–P5 time to accuracy on the mapped ball."""
    from lapy import Solver
    from lapy import TetMesh as LapyTet

    from shapedna import compute_spectrum
    from shapedna.geometry.known_spectra import ball_eigenvalues, box_eigenvalues
    from shapedna.geometry.meshing.polyhedra import box_tet_mesh
    from shapedna.geometry.parametric.solids import ball_solid, straight_tet_mesh

    k = 20
    rows: list[dict] = []
    meshes = [(f"cube n={n}", box_tet_mesh(n=n)) for n in args.cube_sizes]
    meshes += [(f"ball (straight) res={n}", straight_tet_mesh(ball_solid(resolution=n))) for n in args.ball_sizes]
    compute_spectrum(box_tet_mesh(n=4), k=5, degree=1)  # first-call imports out of the timings
    for name, mesh in meshes:
        t_ours, t_lapy = [], []
        for _ in range(args.repeat):  # alternating, so that a drift of the machine's speed hits both
            t = time.perf_counter()
            spec = compute_spectrum(mesh, k=k, degree=1)
            t_ours.append(time.perf_counter() - t)
            t = time.perf_counter()
            ev, _ = Solver(LapyTet(np.array(mesh.points), np.array(mesh.cells)), use_cholmod=True).eigs(k=k)
            t_lapy.append(time.perf_counter() - t)
        ours, t_ours, t_lapy = spec.eigenvalues, statistics.median(t_ours), statistics.median(t_lapy)
        row = {
            "mesh": name,
            "vertices": mesh.n_points,
            "tets": mesh.n_cells,
            "shapedna_s": t_ours,
            "lapy_s": t_lapy,
            "backend": spec.solver.backend,
            "phases": {key: round(val, 3) for key, val in spec.timings.items()},
            "agreement": agreement(ours.tolist(), np.sort(ev).tolist()),
        }
        rows.append(row)
        print(
            f"{name:<24} {mesh.n_points:>7} vertices  shapedna {t_ours:6.2f} s  lapy {t_lapy:6.2f} s  "
            f"agree {row['agreement']:.1e}",
            flush=True,
        )
    cube_exact = box_eigenvalues(1, 1, 1, 2, "neumann")[1]
    print(f"(cube λ2 exact {cube_exact:.6f})")
    lam1 = ball_eigenvalues(1)[0]
    tta: list[dict] = []
    for degree, resolutions in ((1, (1, 2, 4)), (2, (1, 2, 3)), (3, (1, 2)), (4, (1, 2)), (5, (1,))):
        for n in resolutions:
            t = time.perf_counter()
            spec = compute_spectrum(f"ball:resolution={n}", k=1, degree=degree, bc="dirichlet")
            dt = time.perf_counter() - t
            err = float(spec.eigenvalues[0] / lam1 - 1)
            tta.append({"degree": degree, "resolution": n, "n_dofs": spec.n_dofs, "time_s": dt, "lambda1_error": err})
            print(
                f"mapped ball P{degree} res {n}: {spec.n_dofs:>7} DOFs  {dt:6.2f} s  λ1 rel. error {err:.2e}",
                flush=True,
            )
    return {"p1_vs_lapy": rows, "ball_time_to_accuracy": tta}


def write_solids_report(res: dict, path: Path) -> None:
    lines = [
        f"# Solids — {time.strftime('%Y-%m-%d %H:%M')} (do not trust timings taken while other jobs run)",
        "",
        "## P1 on the same tetrahedral mesh: shapedna vs LaPy `Solver(TetMesh)`, k = 20, Neumann, in process",
        "",
        "Median of the repeats, shapedna and LaPy alternating; shapedna's phases are those of its last run.",
        "",
        "| mesh | vertices | tets | shapedna s | LaPy s | shapedna/LaPy | backend | shapedna phases (s) "
        "| max rel. diff |",
        "| --- | ---: | ---: | ---: | ---: | ---: | --- | --- | ---: |",
    ]
    for r in res["p1_vs_lapy"]:
        phases = ", ".join(f"{key} {val:.2f}" for key, val in r["phases"].items())
        lines.append(
            f"| {r['mesh']} | {r['vertices']} | {r['tets']} | {r['shapedna_s']:.2f} | {r['lapy_s']:.2f} "
            f"| {r['shapedna_s'] / r['lapy_s']:.2f} | {r['backend']} | {phases} | {r['agreement']:.1e} |"
        )
    lines += [
        "",
        "## Exact (mapped) unit ball, Dirichlet: error of λ1 = π²",
        "",
        "| degree | resolution | DOFs | time s | λ1 rel. error |",
        "| ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in res["ball_time_to_accuracy"]:
        lines.append(
            f"| {r['degree']} | {r['resolution']} | {r['n_dofs']} | {r['time_s']:.2f} | {r['lambda1_error']:.2e} |"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    path.with_suffix(".json").write_text(json.dumps(res, indent=1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-k", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--levels", type=int, nargs="+", default=[5, 6, 7], help="icosphere levels (5: 10k vertices)")
    parser.add_argument("--quick", action="store_true", help="small meshes only, one repeat")
    parser.add_argument("--skip-p1", action="store_true")
    parser.add_argument("--skip-sphere", action="store_true")
    parser.add_argument("--skip-accuracy", action="store_true", help="skip the time-to-accuracy section")
    parser.add_argument("--out", type=Path, default=HERE / "results" / "latest.md")
    parser.add_argument("--section", choices=("all", "solids"), default="all", help="solids: only the solids section")
    parser.add_argument("--cube-sizes", type=int, nargs="+", default=[8, 16, 24], help="solids: cube divisions")
    parser.add_argument("--ball-sizes", type=int, nargs="+", default=[2, 4], help="solids: ball resolutions")
    args = parser.parse_args(argv)
    if args.quick:
        args.levels, args.repeat = [5], 1
    try:
        import lapy  # noqa: F401
    except ImportError:
        print("the benchmark needs LaPy: pip install -e '.[bench]'", file=sys.stderr)
        return 2
    if args.section == "solids":
        out = HERE / "results" / "solids.md"
        write_solids_report(section_solids(args), out)
        print(f"wrote {out}")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        p1 = [] if args.skip_p1 else section_p1(args, Path(tmp))
    sphere = [] if args.skip_sphere else section_sphere(args)
    tta = None if (args.skip_accuracy or args.quick) else section_time_to_accuracy(args)
    write_report(p1, sphere, args, args.out, tta)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
