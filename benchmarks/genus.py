"""Issue 15, part 3: the Euler characteristic from shapedna's own P3 spectra, k = 500, genus 0, 1 and 2.

    python benchmarks/genus.py [--k 500] [--json FILE]

For the exact sphere (resolution 11), the exact torus R = 2, r = 1 (resolution 24) and the smooth
``double-torus`` (resolution 20): DOFs, seconds for the spectrum, and the heat-trace estimates of
6c₀ (= χ) and the area with their bounds — the area against the exact one (the double torus: its
mass-matrix area, exact to quadrature error) — and whether χ is confident.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time

logger = logging.getLogger("benchmarks.genus")

#: spec, resolution, χ, exact area (None: the mass matrix's, exact geometry)
CASES = (
    ("sphere", 11, 2, 4 * math.pi),
    ("torus:R=2,r=1", 24, 0, 8 * math.pi**2),
    ("double-torus", 20, -2, None),
)


def genus_table(k: int) -> list[dict]:
    """One row per surface: the P3 spectrum's size and time, and what the heat trace reads off it."""
    from shapedna import compute_spectrum
    from shapedna.fingerprint import heat_trace_invariants

    rows = []
    for spec, resolution, chi, area in CASES:
        t0 = time.perf_counter()
        s = compute_spectrum(spec, k=k, degree=3, resolution=resolution)
        seconds = time.perf_counter() - t0
        inv = heat_trace_invariants(s)
        exact_area = area if area is not None else s.measure
        ec = inv.euler_characteristic
        rows.append(
            {
                "shape": spec,
                "chi": chi,
                "dofs": s.n_dofs,
                "seconds": seconds,
                "chi_estimate": ec.value,
                "chi_bound": ec.uncertainty,
                "chi_confident": inv.chi_confident,
                "area_error": inv.area.value / exact_area - 1,
                "area_bound": inv.area.uncertainty / exact_area,
            }
        )
        logger.info("%s: 6c0 = %.4f ± %.4f (χ = %d)", spec, ec.value, ec.uncertainty, chi)
    return rows


def main(argv: list[str] | None = None) -> int:
    """Print the table (and write it as JSON with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--k", type=int, default=500)
    parser.add_argument("--json", help="write the rows to this file")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    rows = genus_table(args.k)
    print(f"| surface | χ | DOFs | s | 6c₀ ± bound | confident | area error ± bound |  (P3, k = {args.k})")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['shape']} | {r['chi']} | {r['dofs']:,} | {r['seconds']:.1f} | "
            f"{r['chi_estimate']:.4f} ± {r['chi_bound']:.4f} | {'yes' if r['chi_confident'] else 'no'} | "
            f"{r['area_error']:.1e} ± {r['area_bound']:.1e} |"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
