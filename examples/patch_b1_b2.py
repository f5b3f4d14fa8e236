"""The paper's patches B1, B1′ and B2 (backs of display dummies): identical shapes coincide, a leaner one is far.

B1 is a bicubic B-spline patch shaped like the back of a display dummy (shoulders, waist, hips,
curved across and along).  B1′ is B1 scaled by 1.7, rotated and translated, with the degree
raised in both directions (5×6 → 9×13 control points of degree 4, its knots now of multiplicity 4)
and meshed anew.  B2 has
a leaner shape (narrower waist, deeper curvature).  Also compared: B1 on a uniform parameter grid
instead of the surface-sensitive lattice, and B1 with its control points moved by up to 0.1 % of
its size.  The paper reports distance 0.079 for B1–B1′ and 45.6 for B2 (fitted-line ("slope")
normalization, n = 50).

    python examples/patch_b1_b2.py           # a few seconds
    python examples/patch_b1_b2.py --quick   # coarser meshes
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from shapedna import compute_spectrum
from shapedna.fingerprint.distance import distance_matrix
from shapedna.fingerprint.normalize import fingerprint
from shapedna.geometry.parametric.nurbs import BSplineSurface

FIGURES = Path(__file__).resolve().parent / "figures"


def clamped_knots(n: int, p: int) -> np.ndarray:
    return np.concatenate([np.zeros(p), np.linspace(0, 1, n - p + 1), np.ones(p)])


def back(*, lean: float = 0.0, name: str = "B1") -> BSplineSurface:
    """A dummy's back: 5 control points across (x), 6 along the spine (y), bicubic, in decimetres.

    ``lean`` = 0 gives B1; ``lean`` = 1 a leaner figure (waist 25 % narrower, shoulders 10 %,
    curved more strongly across).
    """
    across = np.linspace(-1.0, 1.0, 5)
    along = np.linspace(0.0, 6.0, 6)  # hips (0) to shoulders (6)
    half_width = np.array([1.9, 1.75, 1.5, 1.6, 2.0, 2.1]) * (1 - lean * np.array([0.1, 0.2, 0.25, 0.2, 0.1, 0.1]))
    spine = np.array([0.3, 0.0, -0.35, -0.1, 0.35, 0.2])  # sacrum, lumbar hollow, shoulder blades
    curl = (0.9 + 0.5 * lean) * np.array([0.8, 0.8, 0.9, 1.0, 1.1, 1.2])  # how far the sides fall back
    u, v = np.meshgrid(across, np.arange(6), indexing="ij")
    x = u * half_width[v]
    y = along[v] + 0.1 * u**2  # the sides of the shoulders rise slightly
    z = spine[v] - curl[v] * u**2
    cp = np.stack([x, y, z], axis=2)
    return BSplineSurface(cp, clamped_knots(5, 3), clamped_knots(6, 3), 3, 3, name=name)


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about ``axis`` by ``angle`` (Rodrigues)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def b1_prime(b1: BSplineSurface) -> BSplineSurface:
    """B1 scaled by 1.7, rotated by 50° about (1, 2, 3), translated, degree raised to (4, 4)."""
    moved = b1.transformed(1.7 * rotation(np.array([1.0, 2.0, 3.0]), np.radians(50)), np.array([3.0, -7.0, 12.0]))
    out = moved.elevate_degree(0).elevate_degree(1)
    return BSplineSurface(
        out.control_points, out.knots_u, out.knots_v, out.degree_u, out.degree_v, out.weights, name="B1'"
    )


def perturbed(b1: BSplineSurface, rel: float, seed: int = 1) -> BSplineSurface:
    """B1 with every control point moved by a uniform random vector of size up to ``rel`` × the patch size."""
    rng = np.random.default_rng(seed)
    size = float(np.ptp(b1.control_points.reshape(-1, 3), axis=0).max())
    cp = b1.control_points + rng.uniform(-rel, rel, b1.control_points.shape) * size
    return BSplineSurface(cp, b1.knots_u, b1.knots_v, b1.degree_u, b1.degree_v, name="B1 perturbed")


def plot_fingerprints(fps: dict, path: Path) -> Path:
    """Left: the slope-normalized fingerprints; right: their differences from B1's, per index."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    i = np.arange(1, 51)
    ref = fps["B1"].values
    for nm, fp in fps.items():
        ax1.plot(i, fp.values - i, "o-" if nm in ("B1", "B2") else ".", ms=3, lw=0.8, label=nm)
        if nm != "B1":
            ax2.semilogy(i, np.abs(fp.values - ref), ".-", ms=3, lw=0.8, label=f"{nm} − B1")
    ax1.set_xlabel("index i")
    ax1.set_ylabel("λ_i / slope − i")
    ax1.set_title("fingerprints (fitted-line normalization), minus i")
    ax2.set_xlabel("index i")
    ax2.set_ylabel("|difference|")
    ax2.set_title("difference from B1")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="coarser meshes")
    parser.add_argument("--bc", default="dirichlet", choices=("dirichlet", "neumann"))
    parser.add_argument("--out", type=Path, default=FIGURES, help="directory for the figure")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    degree, divisions, grid = (3, 12, 16) if args.quick else (3, 16, 24)
    k = 51 if args.bc == "neumann" else 50  # 50 non-zero eigenvalues either way

    b1 = back()
    b1p = b1_prime(b1)
    b2 = back(lean=1.0, name="B2")
    shapes = {
        "B1": b1.to_surface(h=max(b1.side_lengths()) / divisions),
        "B1'": b1p.to_surface(h=max(b1p.side_lengths()) / (divisions - 3)),
        "B1 grid": b1.to_surface(grid),
        "B1 perturbed": (p := perturbed(b1, 1e-3)).to_surface(h=max(p.side_lengths()) / divisions),
        "B2": b2.to_surface(h=max(b2.side_lengths()) / divisions),
    }
    t0 = time.perf_counter()
    spectra = {name: compute_spectrum(s, k=k, degree=degree, bc=args.bc) for name, s in shapes.items()}
    seconds = time.perf_counter() - t0
    print(f"P{degree}, {args.bc} boundary, {k} eigenvalues each, {seconds:.1f} s for {len(spectra)} spectra")
    for name, s in spectra.items():
        print(f"  {name:13} {s.n_dofs:6d} DOFs  area {s.measure:9.5f}  λ1..3 = {np.round(s.eigenvalues[:3], 5)}")
    names = list(spectra)
    recipes = [
        ("slope", False, "euclidean", "λ/slope, Euclidean (paper)"),
        ("first", False, "euclidean", "λ/λ1, Euclidean"),
        ("area", True, "euclidean", "λ·A/i, Euclidean"),
        ("area", False, "wesd", "λ·A, WESD"),
    ]
    tables = {}
    for norm, rw, dist, label in recipes:
        fps = [fingerprint(spectra[nm], normalization=norm, n=50, reweight=rw) for nm in names]
        tables[label] = distance_matrix(fps, method=dist)
    d = tables["λ/slope, Euclidean (paper)"]
    print("\ndistances from B1 (n = 50)")
    print(f"{'':13}" + "".join(f"{lab[:26]:>28}" for lab in tables))
    for j, nm in enumerate(names):
        print(f"{nm:13}" + "".join(f"{t[0, j]:28.4g}" for t in tables.values()))
    print(f"B1'–B2 (slope): {d[1, 4]:.4g}")
    print("paper (slope, n = 50): B1–B1' 0.079, B2–others 45.6")
    print(f"\nslope-normalized distance matrix (n = 50): {', '.join(names)}")
    print(np.array2string(d, precision=4, suppress_small=True, max_line_width=120))
    fps = {nm: fingerprint(spectra[nm], normalization="slope", n=50) for nm in names}
    fig = plot_fingerprints(fps, args.out / "patch_b1_b2.png")
    print(f"\nfigure: {fig}")
    return {"names": names, "tables": tables, "spectra": spectra, "seconds": seconds}


if __name__ == "__main__":
    main()
