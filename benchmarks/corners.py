"""Polygons with singular corners: Dirichlet eigenvalues against published values, DOFs and time.

Run ``python benchmarks/corners.py`` (``--quick``: the L-shape only).  Cases:

1. **GWW drums** (Gordon–Webb–Wolpert, legs 1): the first 25 Dirichlet eigenvalues of both drums
   against Driscoll's table (T. A. Driscoll, "Eigenmodes of isospectral drums", SIAM Review 39,
   1997; 12 digits, for drums with legs 2: ours are 4 times his), and the two drums against each
   other.  Each drum has two 270° and two 135° corners (α = 2/3 and 4/3), both graded.
2. **L-shape** ``[-1, 1]² ∖ [0, 1] × [-1, 0]``: λ1 = 9.6397238440219410527 (Trefethen–Betcke 2006,
   known to many more digits).
3. **Slit square** ``[-1, 1]²`` cut along ``[0, 1] × {0}``: no published values; two levels
   (degree, mesh, corner ratio and layers all differ) against each other, and λ2 = 5π²/4,
   λ4 = 2π² (exact: eigenfunctions of the square that vanish on the slit).

Each case prints the degree, the mesh (resolution ``m``, corner ratio σ, layers per corner), the DOFs,
the CPU time of ``compute_spectrum`` (user + sys of this process, a fair proxy for single-threaded
work on a shared machine) and the errors.  Results go to ``benchmarks/results/corners.md``/``.json``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
from pathlib import Path

import numpy as np

from shapedna import compute_spectrum
from shapedna.geometry.known_spectra import GWW_DRUMS, L_SHAPE, L_SHAPE_LAMBDA1, SLIT_SQUARE, gww_eigenvalues
from shapedna.geometry.meshing.polygon import polygon_mesh

HERE = Path(__file__).resolve().parent
logger = logging.getLogger("corners")

GWW1, GWW2 = GWW_DRUMS
GWW_EIGS = gww_eigenvalues()
L_LAMBDA1 = L_SHAPE_LAMBDA1
SLIT = SLIT_SQUARE


def solve(vertices: np.ndarray, k: int, degree: int, **mesh_options) -> dict:
    """Mesh, solve (Dirichlet) and time one case."""
    t = os.times()
    mesh = polygon_mesh(vertices, **mesh_options)
    spec = compute_spectrum(mesh, k=k, degree=degree, bc="dirichlet")
    t2 = os.times()
    cpu = t2.user + t2.system - t.user - t.system
    return {"mesh": mesh.source, "degree": degree, "dofs": spec.n_dofs, "cpu_s": cpu, "eigenvalues": spec.eigenvalues}


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the L-shape only")
    parser.add_argument("--out", type=Path, default=HERE / "results", help="directory for corners.md/.json")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    rows: list[dict] = []

    def report(case: str, r: dict, err: float, what: str) -> None:
        row = {"case": case, **{k: v for k, v in r.items() if k != "eigenvalues"}, "error": err, "measure": what}
        rows.append(row)
        values = (case, r["degree"], r["mesh"], r["dofs"], r["cpu_s"], what, err)
        logger.info("%-14s P%d %-52s %7d DOFs %6.1f s CPU  %s %.2e", *values)

    for degree, m in ((6, 4), (8, 4), (8, 6)):
        r = solve(L_SHAPE, 4, degree, resolution=m)
        report("L-shape", r, abs(r["eigenvalues"][0] / L_LAMBDA1 - 1), "λ1 rel. error")
    if not args.quick:
        for degree, opts in (
            (6, {"h": 0.25}),
            (8, {"h": 0.45}),
            (8, {"h": 0.45, "corner_ratio": 0.4}),
            (8, {"h": 0.34}),
        ):
            r1 = solve(GWW1, 25, degree, **opts)
            r2 = solve(GWW2, 25, degree, **opts)
            for name, r in (("GWW1", r1), ("GWW2", r2)):
                report(name, r, float(np.max(np.abs(r["eigenvalues"] / GWW_EIGS - 1))), "max rel. error λ1..25")
            diff = float(np.max(np.abs(r1["eigenvalues"] / r2["eigenvalues"] - 1)))
            report("GWW1 vs GWW2", {**r1, "cpu_s": r1["cpu_s"] + r2["cpu_s"]}, diff, "max rel. diff λ1..25")
        coarse = solve(SLIT, 25, 7, h=0.34, corner_ratio=0.4)
        fine = solve(SLIT, 25, 8, h=0.25)
        diff = float(np.max(np.abs(coarse["eigenvalues"] / fine["eigenvalues"] - 1)))
        report("slit", fine, diff, f"max rel. diff λ1..25 vs P7 σ=0.4 ({coarse['mesh']}, {coarse['dofs']} DOFs)")
        exact = float(np.max(np.abs(fine["eigenvalues"][[1, 3]] / (np.array([1.25, 2]) * np.pi**2) - 1)))
        report("slit", fine, exact, "rel. error of λ2 = 5π²/4, λ4 = 2π²")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "corners.json").write_text(json.dumps(rows, indent=1))
    lines = ["| case | degree | mesh | DOFs | CPU s | measure | value |", "|---|---|---|---|---|---|---|"]
    lines += [
        f"| {r['case']} | P{r['degree']} | `{r['mesh']}` | {r['dofs']:,} | {r['cpu_s']:.1f} | {r['measure']} | "
        f"{r['error']:.2e} |"
        for r in rows
    ]
    (args.out / "corners.md").write_text("\n".join(lines) + "\n")
    return rows


if __name__ == "__main__":
    main()
