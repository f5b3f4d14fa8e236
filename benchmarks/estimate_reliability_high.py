"""The safety factor κ by degree on many meshes: ``E/e`` of the error estimates at P1–P4 against λ(P7).

``e_i = λ_i(P_p) − λ_i(P_{p+1})`` and ``E_i = λ_i(P_p) − Λ_i``, as in
``benchmarks/estimate_reliability.py`` (P1 and P2 on 24 meshes against P4–P8).  Here p = 1–4:

* built-in shapes against their closed-form spectra (sphere, Neumann square, disk, O-grid disk,
  hemisphere);
* triangle meshes (``/work/shared/data/meshes`` and CGAL's ``data/meshes`` up to
  ``--max-vertices``) against ``λ(P7)`` on the same cells.  ``λ(P7) ≥ Λ``, so the ratios are
  *lower* bounds of the true ``E/e``: every one above κ is a proven failure of the bound
  ``Λ ≥ λ − κe``.

Ratios where ``e_i`` is below 1e-8 λ_i (the eigensolver's accuracy) are left out: the rule's
round-off margin covers them.  Run from the project root::

    python benchmarks/estimate_reliability_high.py            # writes results/estimate-reliability-high.md

One process, one BLAS thread, sequential.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from shapedna import compute_spectrum
from shapedna.geometry import known_spectra as ks
from shapedna.geometry import load_shape

HERE = Path(__file__).resolve().parent
SHARED = Path("/work/shared/data/meshes")
CGAL = Path("/tmp/cgal/data/meshes")
DEGREES = (1, 2, 3, 4)
REFERENCE = 7
EXACT = [
    ("sphere r=4", "sphere", 4, ks.sphere_eigenvalues),
    ("square r=8", "square", 8, lambda k: ks.rectangle_eigenvalues(1.0, 1.0, k, bc="neumann")),
    ("disk r=8", "disk", 8, lambda k: ks.disk_eigenvalues(k, bc="neumann")),
    ("disk-ogrid r=4", "disk-ogrid", 4, lambda k: ks.disk_eigenvalues(k, bc="neumann")),
    ("hemisphere r=4", "hemisphere", 4, lambda k: ks.hemisphere_eigenvalues(k, bc="neumann")),
]


def ratios(lam: dict, ref: np.ndarray, nz: int) -> dict:
    """``max E/e`` per degree (index and relative estimate there), over estimates above 1e-8 λ."""
    out = {}
    for p in DEGREES:
        value, e = lam[p][nz:], lam[p][nz:] - lam[p + 1][nz:]
        big = e > 1e-8 * np.abs(value)
        r = np.where(big, (value - ref[nz:]) / np.where(big, e, 1.0), 0.0)
        i = int(np.argmax(r))
        out[p] = {"max": float(r[i]), "index": i + nz, "e_rel": float(e[i] / value[i]), "n": int(big.sum())}
    return out


def case(source, k: int, exact=None, **kw) -> dict:
    shape = load_shape(source, **kw) if isinstance(source, str | Path) else source
    lam, t = {}, time.perf_counter()
    degrees = sorted({*DEGREES, *(p + 1 for p in DEGREES)} | (set() if exact is not None else {REFERENCE}))
    for p in degrees:
        s = compute_spectrum(shape, k=k, degree=p)
        lam[p], nz, n = np.asarray(s.eigenvalues), s.n_zero_modes, s.n_dofs
    ref = exact(k) if exact is not None else lam[REFERENCE]
    return {"vertices": int(load_shape(source, **kw).n_points) if exact is None else None, "dofs_ref": n,
            "seconds": time.perf_counter() - t, "ratios": ratios(lam, ref, nz)}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-vertices", type=int, default=3000)
    ap.add_argument("-k", type=int, default=30)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "estimate-reliability-high.json")
    args = ap.parse_args()
    logging.disable(logging.WARNING)
    rows = []
    for label, spec, res, exact in EXACT:
        rows.append({"case": label, "kind": "exact", **case(spec, args.k, exact, resolution=res)})
        print(rows[-1]["case"], {p: round(v["max"], 2) for p, v in rows[-1]["ratios"].items()}, flush=True)
    meshes = sorted(SHARED.glob("*.off")) + (sorted(CGAL.glob("*.off")) if CGAL.is_dir() else [])
    for path in meshes:
        try:
            shape = load_shape(path)
        except (ValueError, OSError):
            continue
        if getattr(shape, "dim", 2) != 2 or shape.n_points > args.max_vertices or shape.n_points < 50:
            continue
        try:
            row = {"case": f"{path.parent.name}/{path.name}", "kind": "mesh", **case(shape, args.k)}
        except (ValueError, ArithmeticError) as err:
            print(path.name, "failed:", err, flush=True)
            continue
        row["vertices"] = shape.n_points
        rows.append(row)
        print(row["case"], shape.n_points, {p: round(v["max"], 2) for p, v in row["ratios"].items()}, flush=True)
    args.out.write_text(json.dumps(rows, indent=1))
    lines = [
        "# κ by degree: E/e at P1–P4 against λ(P7)",
        "",
        f"`python benchmarks/estimate_reliability_high.py`, {time.strftime('%Y-%m-%d')}, k = {args.k}, meshes up to "
        f"{args.max_vertices} vertices against λ(P{REFERENCE}) (lower bounds of E/e), built-in shapes against "
        "their exact spectra; estimates below 1e-8 λ left out.",
        "",
        "| case | vertices | " + " | ".join(f"max E/e P{p} (i, e/λ)" for p in DEGREES) + " |",
        "|---|---:|" + "---:|" * len(DEGREES),
    ]
    for r in rows:
        cells = [
            f"{r['ratios'][p]['max']:.2f} ({r['ratios'][p]['index']}, {r['ratios'][p]['e_rel']:.1e})" for p in DEGREES
        ]
        lines.append(f"| {r['case']} | {r['vertices'] or '–'} | {' | '.join(cells)} |")
    for kind in ("exact", "mesh"):
        for p in DEGREES:
            worst = max((r for r in rows if r["kind"] == kind), key=lambda r: r["ratios"][p]["max"])
            lines.append(f"\n{kind}, P{p}: largest E/e {worst['ratios'][p]['max']:.2f} ({worst['case']})")
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-4:]))


if __name__ == "__main__":
    main()
