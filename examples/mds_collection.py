"""The paper's Figure 2: a 2-D classical MDS map of the fingerprints of a collection of shapes.

The collection of the paper's Table 2: the unit square by FEM (S1) and its exact spectrum
(SR), the unit disk on a fine (D1) and a coarse (D2) mesh of its exact polar parametrization
and as an inscribed polygon (D3), the isovol polygons I1 and I2, the backs B1, B1′ and B2, and
two car-hood patches H1 and H2 that are deformations of each other.  Fingerprints: Dirichlet
eigenvalues normalized by the slope of the fitted line, first 50 values, Euclidean distances.
Identical shapes (S1/SR, D1/D2, B1/B1′) should land on one spot and similar ones group.

    python examples/mds_collection.py           # ~5 s
    python examples/mds_collection.py --quick   # coarser meshes
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from shapedna import Spectrum, compute_spectrum
from shapedna.fingerprint.distance import distance_matrix
from shapedna.fingerprint.mds import classical_mds
from shapedna.fingerprint.normalize import fingerprint
from shapedna.geometry.known_spectra import disk_eigenvalues, rectangle_eigenvalues
from shapedna.geometry.meshing.polygon import polygon_mesh
from shapedna.geometry.parametric.nurbs import BSplineSurface
from shapedna.plot.figures import plot_mds

sys.path.insert(0, str(Path(__file__).resolve().parent))
from isovol_polygons import S1, S2, bay_polygon
from patch_b1_b2 import b1_prime, back, clamped_knots

FIGURES = Path(__file__).resolve().parent / "figures"
N = 50


def hood(*, bulge: float = 0.0, name: str = "H1") -> BSplineSurface:
    """A car hood: 6 control points across, 5 from the grille to the windscreen, bicubic, in decimetres.

    Crowned across and rising towards the windscreen; ``bulge`` raises a power dome in the middle
    and pulls the front edge down (H2 = the hood deformed with ``bulge = 2``).
    """
    across = np.linspace(-1.0, 1.0, 6)
    along = np.linspace(0.0, 1.0, 5)
    u, v = np.meshgrid(across, along, indexing="ij")
    x = 7.0 * u * (1 - 0.08 * v)  # slightly narrower at the windscreen
    y = 9.0 * v + 0.6 * u**2  # the front corners swept back
    z = 2.2 * v**1.5 - 0.9 * u**2  # rises to the windscreen, crowned across
    z = z + bulge * (0.9 * np.exp(-((u / 0.45) ** 2) - ((v - 0.5) / 0.35) ** 2) - 0.5 * (1 - v) ** 3)
    return BSplineSurface(np.stack([x, y, z], axis=2), clamped_knots(6, 3), clamped_knots(5, 3), 3, 3, name=name)


def collection(quick: bool) -> dict[str, Spectrum]:
    """Spectra of the collection (Dirichlet, 50 eigenvalues each)."""
    degree = 3
    divisions = 10 if quick else 14

    def patch(p: BSplineSurface, coarser: int = 0) -> Spectrum:
        surface = p.to_surface(h=max(p.side_lengths()) / (divisions - coarser))
        return compute_spectrum(surface, k=N, degree=degree, bc="dirichlet")

    def spec(shape, **kw) -> Spectrum:
        return compute_spectrum(shape, k=N, degree=degree, bc="dirichlet", **kw)

    exact_square = Spectrum(
        eigenvalues=rectangle_eigenvalues(1.0, 1.0, N, bc="dirichlet"),
        degree=None,
        n_dofs=0,
        boundary="dirichlet",
        measure=1.0,
        has_boundary=True,
        source="unit square, exact π²(m² + n²)",
        exact=True,
    )
    b1 = back()
    return {
        "S1": spec("square", resolution=10 if quick else 16),
        "SR": exact_square,
        "D1": spec("disk", resolution=16 if quick else 24),
        "D2": spec("disk", resolution=8 if quick else 10),
        "D3": spec("polygon-disk", resolution=8 if quick else 10),
        "I1": spec(polygon_mesh(bay_polygon(S1), h=0.4 if quick else 0.3)),
        "I2": spec(polygon_mesh(bay_polygon(S2), h=0.4 if quick else 0.3)),
        "B1": patch(b1),
        "B1'": patch(b1_prime(b1), coarser=3),  # another mesh, not just B1's scaled
        "B2": patch(back(lean=1.0, name="B2")),
        "H1": patch(hood()),
        "H2": patch(hood(bulge=2.0, name="H2")),
    }


GROUPS = {"S": "square", "D": "disk", "I": "isovol", "B": "backs", "H": "hoods"}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="coarser meshes")
    parser.add_argument("--out", type=Path, default=FIGURES, help="directory for the figure")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    spectra = collection(args.quick)
    seconds = time.perf_counter() - t0
    names = list(spectra)
    print(f"{len(names)} shapes, Dirichlet, {N} eigenvalues each, {seconds:.1f} s")
    for nm, s in spectra.items():
        print(f"  {nm:4} {s.n_dofs:6d} DOFs  area {s.measure:9.5f}  {s.source}")
    exact_disk = disk_eigenvalues(N, bc="dirichlet")
    for nm in ("D1", "D2", "D3"):
        err = np.abs(spectra[nm].eigenvalues / exact_disk - 1)
        print(f"  {nm}: relative error λ1 {err[0]:.2e}, max over λ1..λ50 {err.max():.2e} (exact: Bessel zeros²)")
    err = np.abs(spectra["S1"].eigenvalues / spectra["SR"].eigenvalues - 1)
    print(f"  S1: relative error λ1 {err[0]:.2e}, max over λ1..λ50 {err.max():.2e} (exact: π²(m² + n²))")

    fps = [fingerprint(spectra[nm], normalization="slope", n=N) for nm in names]
    d = distance_matrix(fps)
    d = 0.5 * (d + d.T)
    print(f"\nslope-normalized Euclidean distances (n = {N})")
    print("      " + "".join(f"{nm:>7}" for nm in names))
    for nm, row in zip(names, d, strict=True):
        print(f"{nm:6}" + "".join(f"{x:7.2f}" for x in row))
    coords, explained = classical_mds(d, 2)
    groups = [GROUPS[nm[0]] for nm in names]
    fig, _ = plot_mds(coords, names, args.out / "mds_collection.png", explained=explained, groups=groups)
    pairs = [("S1", "SR"), ("D1", "D2"), ("D1", "D3"), ("B1", "B1'"), ("B1", "B2"), ("H1", "H2"), ("I1", "I2")]
    print("\n" + ", ".join(f"{a}–{b} {d[names.index(a), names.index(b)]:.3g}" for a, b in pairs))
    off = d[~np.eye(len(d), dtype=bool)]
    print(f"median distance between all shapes {np.median(off):.3g}; MDS shows {100 * explained:.1f} % of the variance")
    print(f"\nfigure: {fig}\ntotal {time.perf_counter() - t0:.1f} s")
    return {"names": names, "d": d, "coords": coords, "explained": explained, "spectra": spectra}


if __name__ == "__main__":
    main()
