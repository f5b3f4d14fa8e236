"""Issue 15's accuracy frontier, parts 2 and 3: the sphere with P3 per DOF, invariants from exact spectra.

    python benchmarks/accuracy.py [--skip-sphere] [--skip-invariants] [--quick]

Sphere: the l = 10 cluster of the unit sphere (21 copies of 110, ``eigenvalues[100:121]``, k = 122) with
P3 on each map — the default ``gnomonic`` (20 projected icosahedron faces) and ``slerp`` at
resolutions 7, 8, 11 (and 16), ``latlon`` with ``aspect=0.8`` at 27 and 40 rows — DOFs, seconds, the
relative errors of ``eigenvalues[100]`` (λ101 counting λ1 = 0: the cluster's lowest member) and
``[101]``, the worst of the cluster and the worst of eigenvalues 1..120, and the per-DOF constants
``error · DOFs³`` (P3: error ∝ h⁶ ∝ DOFs⁻³) of the lowest and the worst — against the seed paper's
P3 (3.3e-5 at 5,447 nodes, 3.6e-6 at 11,522).  Invariants: area, boundary length and 6c₀ with
their bounds from 1,000 exact eigenvalues of the disk, annuli 0.3/0.5/0.7, hemisphere (Dirichlet and
Neumann), sphere and flat torus.
"""

from __future__ import annotations

import argparse
import logging
import time

import numpy as np

logger = logging.getLogger("benchmarks.accuracy")

SEED_P3 = ((5447, 3.3e-5), (11522, 3.6e-6))


#: Maps of the sphere table: spec and resolutions (full run, ``--quick``).
SPHERE_MAPS = (
    ("sphere", (7, 8, 11, 16), (7, 8)),
    ("sphere:map=slerp", (7, 8, 11), (8,)),
    ("sphere:map=latlon,aspect=0.8", (27, 40), (27,)),
)


def sphere_table(quick: bool = False) -> list[dict]:
    """P3 on each sphere map: DOFs, time and the relative errors of the l = 10 cluster (110)."""
    from shapedna import compute_spectrum
    from shapedna.geometry.known_spectra import sphere_eigenvalues

    exact = sphere_eigenvalues(122)[1:121]
    rows = []
    for spec, full, short in SPHERE_MAPS:
        for n in short if quick else full:
            t0 = time.perf_counter()
            s = compute_spectrum(spec, k=122, degree=3, resolution=n)
            dt = time.perf_counter() - t0
            err = s.eigenvalues[1:121] / exact - 1  # err[i]: eigenvalues[i + 1]; the cluster is err[99:120]
            row = {"map": spec, "resolution": n, "dofs": s.n_dofs, "seconds": dt}
            row |= {"lowest": err[99], "second": err[100], "cluster": err[99:].max(), "worst": np.abs(err).max()}
            row |= {"c_lowest": row["lowest"] * s.n_dofs**3, "c_cluster": row["cluster"] * s.n_dofs**3}
            rows.append(row)
            logger.info("%s P3 resolution %d: %d DOFs, %.2f s, λ101 error %.2e", spec, n, s.n_dofs, dt, err[99])
    return rows


def invariant_cases(k: int) -> dict[str, tuple]:
    """Exact spectra with their area, boundary length (None: closed) and χ."""
    from shapedna.geometry.known_spectra import (
        annulus_eigenvalues,
        disk_eigenvalues,
        flat_torus_eigenvalues,
        hemisphere_eigenvalues,
        sphere_eigenvalues,
    )

    cases: dict[str, tuple] = {}
    for bc in ("dirichlet", "neumann"):
        cases[f"disk {bc}"] = (disk_eigenvalues(k, bc=bc), bc, False, np.pi, 2 * np.pi, 1)
        for a in (0.3, 0.5, 0.7):
            lam = annulus_eigenvalues(k, a, 1.0, bc)
            cases[f"annulus {a} {bc}"] = (lam, bc, False, np.pi * (1 - a * a), 2 * np.pi * (1 + a), 0)
        cases[f"hemisphere {bc}"] = (hemisphere_eigenvalues(k, bc=bc), bc, False, 2 * np.pi, 2 * np.pi, 1)
    cases["sphere"] = (sphere_eigenvalues(k), "neumann", True, 4 * np.pi, None, 2)
    cases["flat torus 1×2"] = (flat_torus_eigenvalues(k, 1.0, 2.0), "neumann", True, 2.0, None, 0)
    return cases


def invariants_table(k: int) -> list[dict]:
    """Relative errors and bounds of area and length, 6c₀ − χ and its bound, confidence."""
    from shapedna.fingerprint import heat_trace_invariants

    rows = []
    for name, (lam, bc, closed, area, length, chi) in invariant_cases(k).items():
        inv = heat_trace_invariants(lam, boundary=bc, closed=closed)
        row = {
            "case": name,
            "area_error": inv.area.value / area - 1,
            "area_bound": inv.area.uncertainty / area,
            "chi_error": inv.euler_characteristic.value - chi,
            "chi_bound": inv.euler_characteristic.uncertainty,
            "confident": inv.chi_confident and inv.chi == chi,
        }
        if length is not None:
            row["length_error"] = inv.boundary_length.value / length - 1
            row["length_bound"] = inv.boundary_length.uncertainty / length
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run the selected tables and print them."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skip-sphere", action="store_true")
    parser.add_argument("--skip-invariants", action="store_true")
    parser.add_argument("--quick", action="store_true", help="fewer sphere levels and 200 eigenvalues only")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if not args.skip_sphere:
        rows = sphere_table(args.quick)
        print("| P3 sphere | res. | DOFs | s | [100] | [101] | worst l=10 | worst 1..120 | [100]·DOFs³ | worst·DOFs³ |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for r in rows:
            print(
                f"| {r['map']} | {r['resolution']} | {r['dofs']:,} | {r['seconds']:.1f} | {r['lowest']:.2e} | "
                f"{r['second']:.2e} | {r['cluster']:.2e} | {r['worst']:.2e} | {r['c_lowest']:.2e} | "
                f"{r['c_cluster']:.2e} |"
            )
        for dofs, err in SEED_P3:
            print(f"seed P3: {err:.1e} at {dofs:,} nodes (error·DOFs³ = {err * dofs**3:.2e})")
    if not args.skip_invariants:
        print("| exact spectrum | area error ± bound | length error ± bound | 6c₀ − χ ± bound | χ confident |")
        print("| --- | --- | --- | --- | --- |")
        for r in invariants_table(200 if args.quick else 1000):
            length = f"{r['length_error']:+.1e} ± {r['length_bound']:.1e}" if "length_error" in r else "—"
            print(
                f"| {r['case']} | {r['area_error']:+.1e} ± {r['area_bound']:.1e} | {length} | "
                f"{r['chi_error']:+.4f} ± {r['chi_bound']:.4f} | {r['confident']} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
