"""How reliable are the a-posteriori eigenvalue error estimates ``Spectrum.errors``?

``compute_spectrum(..., degree=p, estimate_errors=True)`` sets ``e_i = λ_i(P_p) − λ_i(P_{p+1})``,
both on the same cells.  For conforming nested spaces min-max gives
``λ_i(P_p) ≥ λ_i(P_{p+1}) ≥ Λ_i``, where ``Λ_i`` is the exact eigenvalue of the discretized
geometry, so the true error ``E_i = λ_i(P_p) − Λ_i`` is at least ``e_i``.  This benchmark
measures the ratio ``r_i = E_i / e_i`` over the non-zero eigenvalues (the ``n_zero_modes``
first values are skipped), for p = 1 and p = 2.  An identification rule that takes
``Λ_i ∈ [λ_i − κ e_i, λ_i − e_i]`` is safe when ``κ ≥ max r_i``.

Reference ``Λ``:

* built-in shapes with a closed-form spectrum (``sphere``, Neumann ``square``, ``disk``,
  ``disk-ogrid``, Neumann ``hemisphere``; :mod:`shapedna.geometry.known_spectra`), at two
  resolutions each.  The exact shapes are curved (the integrals are taken on the true surface),
  the square is exactly meshed;
* real triangle meshes (``/work/shared/data/meshes`` and CGAL's ``data/meshes``): no closed form,
  so ``Λ ≈ λ(P4)`` on the same mesh.  ``λ(P4) ≥ Λ``, so ``E`` is then underestimated by
  ``λ(P4) − Λ``; the P3 → P4 change relative to ``e`` (``ref_gap``), ``r`` with the P3
  reference and, on meshes up to ``--p6-max-vertices``, ``r`` with a P6 reference show how far
  the reference has converged (every vertex of a curved polyhedral surface is a cone point, so
  convergence in p on a fixed mesh is slow).  Meshes above ``--max-vertices`` are skipped (P4
  would take too long).

For every case and p the script reports the median, 99th percentile and maximum of ``r_i``
(with the eigenvalue index of the maximum and its distance to the nearest other eigenvalue in
units of ``E``: near-crossings, where the modes are ordered differently at p and p + 1, give the
largest ratios; the maximum over the isolated eigenvalues, gap > 2E, is reported apart),
the minimum (below 1 means the bound
``λ(P_{p+1}) ≥ Λ`` failed against the reference), the median relative estimate ``e_i/λ_i`` (how
wide the budget is) and the seconds.  Meshes are solved once with the largest k and
reported for each k in the list (``λ_1..λ_30`` of a k = 50 solve are those of a k = 30 solve,
to the solver's tolerance).  Everything runs sequentially in one process.

Run from the project root::

    python benchmarks/estimate_reliability.py           # k = 30 (shapes), k = 30 and 50 (meshes)
    python benchmarks/estimate_reliability.py --quick   # k = 30, fewer cases (about a minute)

Writes ``benchmarks/results/estimate-reliability.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
import warnings
from pathlib import Path

import numpy as np

from shapedna import compute_spectrum
from shapedna.geometry import known_spectra as ks

HERE = Path(__file__).resolve().parent
SHARED = Path("/work/shared/data/meshes")
CGAL = Path("/tmp/cgal/data/meshes")

#: (label, spec, resolution, exact-spectrum function of k)
EXACT_CASES = [
    ("sphere r=4", "sphere", 4, ks.sphere_eigenvalues),
    ("sphere r=8", "sphere", 8, ks.sphere_eigenvalues),
    ("square r=8", "square", 8, lambda k: ks.rectangle_eigenvalues(1.0, 1.0, k, bc="neumann")),
    ("square r=16", "square", 16, lambda k: ks.rectangle_eigenvalues(1.0, 1.0, k, bc="neumann")),
    ("disk r=8", "disk", 8, lambda k: ks.disk_eigenvalues(k, bc="neumann")),
    ("disk r=16", "disk", 16, lambda k: ks.disk_eigenvalues(k, bc="neumann")),
    ("disk-ogrid r=4", "disk-ogrid", 4, lambda k: ks.disk_eigenvalues(k, bc="neumann")),
    ("disk-ogrid r=8", "disk-ogrid", 8, lambda k: ks.disk_eigenvalues(k, bc="neumann")),
    ("hemisphere r=4", "hemisphere", 4, lambda k: ks.hemisphere_eigenvalues(k, bc="neumann")),
    ("hemisphere r=8", "hemisphere", 8, lambda k: ks.hemisphere_eigenvalues(k, bc="neumann")),
]
QUICK_EXACT = ("sphere r=4", "square r=8", "disk r=8", "disk-ogrid r=4")

SHARED_MESHES = [
    "sphere966.off", "hand.off", "elephant-with-holes.off", "cow.off", "femur.off", "knot1.off",
    "fandisk.off", "blobby_3cc.off", "cylinder.off", "double-torus-example.off", "armadillo.off",
    "bunny00.off",
]  # fmt: skip
CGAL_MESHES = [
    "pig.off", "cylinder.off", "elephant.off", "triceratops.off", "dino.off", "homer.off", "bull.off",
    "lion.off", "camel.off", "mannequin-devil.off", "bear.off", "man.off",
]  # fmt: skip
QUICK_MESHES = ("shared/hand.off", "shared/elephant-with-holes.off", "cgal/pig.off", "cgal/elephant.off",
                "cgal/triceratops.off")  # fmt: skip


def ratio_stats(lam: np.ndarray, e: np.ndarray, ref: np.ndarray, nz: int) -> dict:
    """Statistics of ``r_i = (λ_i − ref_i) / e_i`` over the non-zero indices ``i ≥ nz``."""
    idx = np.arange(nz, len(lam))
    lam_all = lam
    lam, e, ref = lam[idx], e[idx], ref[idx]
    E = lam - ref
    zero = e <= 0
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(zero, np.inf, E / np.where(zero, 1.0, e))
    finite = np.isfinite(r)
    rf = r[finite]
    imax = int(np.argmax(r))  # an infinite ratio wins: that is a zero estimate with a non-zero error
    # distance to the nearest computed eigenvalue outside its own (numerically) multiple eigenvalue, zero modes
    # included, in units of the true error: below about 1 the modes may be ordered differently at p and p + 1,
    # and the index-wise estimate mixes them
    full = np.asarray(lam_all)
    gap = np.empty(len(idx))
    for n, j in enumerate(idx):
        d = np.abs(full - full[j])
        d = d[d > 1e-8 * max(abs(full[j]), 1.0)]
        gap[n] = d.min() if d.size else np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        gap_over_E = gap / np.abs(E)
    isolated = finite & (gap_over_E > 2.0)
    # the eigenvalues within 1 % of the maximizing one (itself included): a multiple eigenvalue or a cluster
    neighbours = np.abs(lam - lam[imax]) <= 1e-2 * abs(lam[imax])
    return {
        "n": len(idx),
        "median": float(np.median(rf)) if rf.size else None,
        "p99": float(np.percentile(rf, 99)) if rf.size else None,
        "max": float(r[imax]),
        "argmax": int(idx[imax]),
        "lambda_at_max": float(lam[imax]),
        "e_at_max": float(e[imax]),
        "E_at_max": float(E[imax]),
        "e_rel_at_max": float(e[imax] / abs(lam[imax])),
        "cluster_size_at_max": int(neighbours.sum()),
        "gap_over_E_at_max": float(gap_over_E[imax]),
        "max_isolated": float(np.max(r[isolated])) if isolated.any() else None,
        "n_isolated": int(isolated.sum()),
        "min": float(np.min(r)),
        "argmin": int(idx[int(np.argmin(r))]),
        "n_zero_estimates": int(zero.sum()),
        "n_below_1": int(np.sum(r < 1.0)),
        "median_e_rel": float(np.median(e / np.abs(lam))),
        "median_E_rel": float(np.median(np.abs(E) / np.abs(lam))),
    }


def spectra_with_estimates(source, k: int, **kw) -> tuple[dict, dict, dict, dict]:
    """P1 and P2 spectra with estimates: eigenvalues, estimates and seconds per p, plus shape facts."""
    lam, err, secs = {}, {}, {}
    info: dict = {}
    for p in (1, 2):
        t = time.perf_counter()
        s = compute_spectrum(source, k=k, degree=p, estimate_errors=True, **kw)
        secs[p] = time.perf_counter() - t
        lam[p], err[p] = np.asarray(s.eigenvalues), np.asarray(s.errors)
        if p == 1:
            info = {"vertices": int(s.n_dofs), "n_zero_modes": int(s.n_zero_modes), "components": s.n_components}
        info[f"dofs_p{p}"] = int(s.n_dofs)
    return lam, err, secs, info


def exact_case(label: str, spec: str, resolution: int, exact, k: int) -> dict:
    """One built-in shape against its closed-form spectrum."""
    lam, err, secs, info = spectra_with_estimates(spec, k, resolution=resolution)
    ref = exact(k)
    nz = info["n_zero_modes"]
    out = {"case": label, "kind": "exact", "spec": spec, "resolution": resolution, **info, "rows": []}
    for p in (1, 2):
        out["rows"].append({"p": p, "k": k, "seconds": secs[p], **ratio_stats(lam[p], err[p], ref, nz)})
    return out


def mesh_case(label: str, path: Path, ks_: list[int], p6_max_vertices: int) -> dict:
    """One triangle mesh against its P4 spectrum (and P3's, and P6's up to ``p6_max_vertices``) on the same cells."""
    kmax = max(ks_)
    lam, err, secs, info = spectra_with_estimates(path, kmax)
    ref_lam, ref_secs = {}, {}
    for q in (3, 4) if info["vertices"] > p6_max_vertices else (3, 4, 6):
        t = time.perf_counter()
        ref_lam[q] = np.asarray(compute_spectrum(path, k=kmax, degree=q).eigenvalues)
        ref_secs[q] = time.perf_counter() - t
    nz = info["n_zero_modes"]
    # consistency: the P2 run's estimate is λ(P2) − λ(P3) on the same cells
    p3_from_estimate = lam[2] - err[2]
    info["p3_consistency"] = float(np.max(np.abs(p3_from_estimate[nz:] - ref_lam[3][nz:]) / np.abs(ref_lam[3][nz:])))
    out = {"case": label, "kind": "mesh", "path": str(path), **info, "reference": "P4",
           "reference_seconds": ref_secs, "rows": []}  # fmt: skip
    for k in ks_:
        for p in (1, 2):
            sl = slice(0, k)
            row: dict = {"p": p, "k": k, "seconds": secs[p] if k == kmax else None}
            row.update(ratio_stats(lam[p][sl], err[p][sl], ref_lam[4][sl], nz))
            # how far the reference has moved from P3 to P4, in units of the estimate
            gap = (ref_lam[3][sl] - ref_lam[4][sl])[nz:]
            e = err[p][sl][nz:]
            with np.errstate(divide="ignore", invalid="ignore"):
                g = np.where(e > 0, gap / np.where(e > 0, e, 1.0), np.inf)
            row["ref_gap_over_e_median"] = float(np.median(g))
            row["ref_gap_over_e_max"] = float(np.max(g))
            if 6 in ref_lam:  # a check of the P4 reference on the smaller meshes
                r6 = ratio_stats(lam[p][sl], err[p][sl], ref_lam[6][sl], nz)
                row["with_P6_reference"] = {key: r6[key] for key in ("median", "p99", "max", "argmax")}
            if p == 1:
                r3 = ratio_stats(lam[1][sl], err[1][sl], ref_lam[3][sl], nz)
                row["with_P3_reference"] = {key: r3[key] for key in ("median", "p99", "max", "argmax")}
            out["rows"].append(row)
    return out


def mesh_list(quick: bool) -> list[tuple[str, Path]]:
    """``(label, path)`` of the meshes to run: the shared ones, then CGAL's (without those already shared)."""
    cases = [(f"shared/{n}", SHARED / n) for n in SHARED_MESHES]
    cases += [(f"cgal/{n}", CGAL / n) for n in CGAL_MESHES]
    if quick:
        cases = [c for c in cases if c[0] in QUICK_MESHES]
    return cases


def off_vertices(path: Path) -> int | None:
    """The vertex count in an OFF header (``None`` if it cannot be read cheaply)."""
    try:
        with path.open() as f:
            for line in f:
                line = line.split("#", 1)[0].strip()
                if not line:
                    continue
                words = line.split()
                if words[0].upper().endswith("OFF"):
                    words = words[1:]
                    if not words:
                        continue
                return int(words[0])
    except (OSError, ValueError, IndexError):
        return None
    return None


def fmt(x, digits: int = 3) -> str:
    """A number for the table."""
    if x is None:
        return "–"
    if isinstance(x, float) and not np.isfinite(x):
        return "inf" if x > 0 else "nan"
    return f"{x:.{digits}g}"


def write_markdown(results: dict, path: Path) -> None:
    """The readable table."""
    lines = [
        "# Reliability of the error estimates e = λ(P_p) − λ(P_{p+1})",
        "",
        f"`python benchmarks/estimate_reliability.py{' --quick' if results['quick'] else ''}`, "
        f"{results['date']}, {results['total_seconds']:.0f} s in all.",
        "",
        "r = E/e with E = λ(P_p) − Λ over the non-zero eigenvalues (index i counts the zero modes: λ_0 = 0). "
        "Λ: exact spectrum for the built-in shapes, λ(P4) on the same mesh for the meshes. "
        "`ref gap` = max (λ(P3) − λ(P4))/e; `r (P3 ref)` = max r with λ(P3) as reference (p = 1). "
        "`gap/E at max`: distance from the maximizing λ_i(P_p) to its nearest computed neighbour over E_i "
        "(multiple eigenvalues counted once; below ~1 the modes can be ordered differently at p and p + 1). "
        "`max E/e isolated`: the max over the eigenvalues with gap/E > 2. "
        "`P6 ref`: r with λ(P6) as reference (meshes up to `--p6-max-vertices`, default 7000). "
        "Seconds: the p run with its estimate (p and p + 1); on meshes given for the largest k only.",
        "",
        "| case | vertices | p | k | median E/e | p99 E/e | max E/e (i) | gap/E at max | max E/e isolated | "
        "min E/e | median e/λ | ref gap | max r (P3 ref) | median / max r (P6 ref) | s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for c in results["cases"]:
        if "error" in c or "skipped" in c:
            continue
        for r in c["rows"]:
            p3 = r.get("with_P3_reference", {}).get("max")
            p6 = r.get("with_P6_reference")
            p6s = f"{fmt(p6['median'])} / {fmt(p6['max'])} ({p6['argmax']})" if p6 else "–"
            lines.append(
                f"| {c['case']} | {c['vertices']} | {r['p']} | {r['k']} | {fmt(r['median'])} | {fmt(r['p99'])} | "
                f"{fmt(r['max'])} ({r['argmax']}) | {fmt(r['gap_over_E_at_max'], 2)} | {fmt(r['max_isolated'])} | "
                f"{fmt(r['min'])} | {fmt(r['median_e_rel'], 2)} | {fmt(r.get('ref_gap_over_e_max'), 2)} | {fmt(p3)} | "
                f"{p6s} | {fmt(r['seconds'], 2)} |"
            )
    lines += ["", "## Overall", ""]
    for key, o in results["overall"].items():
        lines.append(
            f"- {key}: max E/e = {fmt(o['max'], 4)} ({o['case']}, k = {o['k']}, i = {o['argmax']}, "
            f"λ = {o['lambda']:.6g}, e/λ = {o['e_rel']:.2g}, {o['cluster']} eigenvalue(s) within 1 %); "
            f"max p99 = {fmt(o['max_p99'], 4)}; min E/e = {fmt(o['min'], 4)} ({o['min_case']}); "
            f"max over isolated eigenvalues = {fmt(o['max_isolated'], 4)} ({o['max_isolated_case']})"
            + (
                f"; max with the P6 reference = {fmt(o['max_P6_reference'], 4)} ({o['max_P6_reference_case']})"
                if o["max_P6_reference"] is not None
                else ""
            )
        )
    skipped = [c for c in results["cases"] if "error" in c or "skipped" in c]
    if skipped:
        lines += ["", "## Not run", ""]
        lines += [f"- {c['case']}: {c.get('error') or c.get('skipped')}" for c in skipped]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def overall(cases: list[dict]) -> dict:
    """Largest ratio per (kind, p) and over all cases per p."""
    out = {}
    for kind in ("exact", "mesh", "all"):
        for p in (1, 2):
            best = None
            best_p99 = -np.inf
            worst_min = None
            best_iso: tuple[float, str] = (-np.inf, "")
            best_p6: tuple[float, str] = (-np.inf, "")
            for c in cases:
                if "rows" not in c or (kind != "all" and c["kind"] != kind):
                    continue
                for r in c["rows"]:
                    if r["p"] != p:
                        continue
                    if best is None or r["max"] > best[1]["max"]:
                        best = (c, r)
                    if r["p99"] is not None:
                        best_p99 = max(best_p99, r["p99"])
                    if worst_min is None or r["min"] < worst_min[1]["min"]:
                        worst_min = (c, r)
                    if r["max_isolated"] is not None and r["max_isolated"] > best_iso[0]:
                        best_iso = (r["max_isolated"], f"{c['case']} k={r['k']}")
                    p6 = r.get("with_P6_reference")
                    if p6 and p6["max"] > best_p6[0]:
                        best_p6 = (p6["max"], f"{c['case']} k={r['k']} i={p6['argmax']}")
            if best is None:
                continue
            c, r = best
            out[f"{kind} p={p}"] = {
                "max": r["max"], "case": c["case"], "k": r["k"], "argmax": r["argmax"], "lambda": r["lambda_at_max"],
                "e_rel": r["e_rel_at_max"], "cluster": r["cluster_size_at_max"], "max_p99": float(best_p99),
                "min": worst_min[1]["min"], "min_case": f"{worst_min[0]['case']} k={worst_min[1]['k']} "
                f"i={worst_min[1]['argmin']}",
                "max_isolated": best_iso[0] if best_iso[1] else None, "max_isolated_case": best_iso[1],
                "max_P6_reference": best_p6[0] if best_p6[1] else None, "max_P6_reference_case": best_p6[1],
            }  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the cases and write the JSON and Markdown results."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="k = 30 and a handful of cases")
    ap.add_argument("--max-vertices", type=int, default=20000, help="skip larger meshes (P4 too slow)")
    ap.add_argument(
        "--p6-max-vertices", type=int, default=7000, help="also take the P6 reference on meshes up to this size"
    )
    ap.add_argument("--out", type=Path, default=HERE / "results" / "estimate-reliability.json")
    args = ap.parse_args(argv)
    logging.disable(logging.WARNING)
    warnings.simplefilter("ignore")

    t_start = time.perf_counter()
    cases: list[dict] = []
    for label, spec, res, exact in EXACT_CASES:
        if args.quick and label not in QUICK_EXACT:
            continue
        print(f"{label} ...", flush=True)
        cases.append(exact_case(label, spec, res, exact, 30))
    mesh_ks = [30] if args.quick else [30, 50]
    for label, path in mesh_list(args.quick):
        nv = off_vertices(path) if path.is_file() else None
        if not path.is_file():
            cases.append({"case": label, "kind": "mesh", "error": "file not found"})
            print(f"{label}: not found", flush=True)
            continue
        if nv is not None and nv > args.max_vertices:
            cases.append({"case": label, "kind": "mesh", "skipped": f"{nv} vertices > {args.max_vertices}"})
            print(f"{label}: skipped ({nv} vertices)", flush=True)
            continue
        print(f"{label} ...", flush=True)
        t = time.perf_counter()
        try:
            c = mesh_case(label, path, mesh_ks, args.p6_max_vertices)
        except Exception as err:  # a benchmark over real files: record and go on
            cases.append({"case": label, "kind": "mesh", "error": f"{type(err).__name__}: {err}"})
            print(f"  failed: {type(err).__name__}: {err}", flush=True)
            continue
        c["total_seconds"] = time.perf_counter() - t
        cases.append(c)
        last = cases[-1]["rows"]
        print("  " + "; ".join(f"p={r['p']} k={r['k']} max r={r['max']:.3g}" for r in last), flush=True)

    results = {
        "quick": args.quick,
        "date": time.strftime("%Y-%m-%d"),
        "total_seconds": time.perf_counter() - t_start,
        "cases": cases,
        "overall": overall(cases),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=1, default=float), encoding="utf-8")
    write_markdown(results, args.out.with_suffix(".md"))
    for key, o in results["overall"].items():
        print(f"{key}: max E/e = {o['max']:.4g} ({o['case']}, k={o['k']}, i={o['argmax']}); min = {o['min']:.4g}")
    print(f"total {results['total_seconds']:.0f} s; wrote {args.out} and {args.out.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
