"""Two drums with equal area, perimeter, angle sum, incircle and circumcircle, told apart by their spectra.

Our pair, after the paper's Isovol I1 and I2: the rectangle [0, 6] × [0, 2] with a square bay of
side 1 cut into its north edge at x ∈ [s, s + 1].  I1 has the bay near the west end (s = 0.5),
I2 in the middle (s = 2.5).  Moving the bay (s from 0.5 to 2.5) changes the shape but none of
area 11, perimeter 18, angle sum 6π (8 corners), incircle radius 1 (the 2 × 2 square east of
the bay always fits) or circumcircle radius √10 (the outer rectangle's corners stay) — so the
deformation keeps all of them exactly, as the paper's does.  The Dirichlet eigenvalues (fixed
membrane) move continuously with s; the mirror image (s → 5 − s) has the same spectrum.

    python examples/isovol_polygons.py           # ~20 s
    python examples/isovol_polygons.py --quick   # coarser mesh, fewer steps
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from shapedna import compute_spectrum
from shapedna.fingerprint.distance import distance
from shapedna.fingerprint.normalize import fingerprint
from shapedna.geometry.meshing.polygon import interior_angles, polygon_mesh

FIGURES = Path(__file__).resolve().parent / "figures"
LENGTH, HEIGHT, BAY = 6.0, 2.0, 1.0
S1, S2 = 0.5, 2.5


def bay_polygon(s: float) -> np.ndarray:
    """Counter-clockwise vertices of the rectangle with the north bay at ``x ∈ [s, s + 1]``."""
    if not 0 < s < LENGTH - BAY:
        raise ValueError(f"the bay must lie inside the north edge: 0 < s < {LENGTH - BAY}, got {s}")
    top, bottom = HEIGHT, HEIGHT - BAY
    return np.array(
        [[0, 0], [LENGTH, 0], [LENGTH, top], [s + BAY, top], [s + BAY, bottom], [s, bottom], [s, top], [0, top]],
        dtype=float,
    )


def invariants(p: np.ndarray) -> dict[str, float]:
    """Area (shoelace), perimeter, angle sum, circumradius (smallest enclosing circle) and inradius.

    The circumradius is exact here: the outer rectangle's corners are vertices and the smallest
    circle through them holds the rest.  The inradius is the largest distance to the boundary
    over a 0.005 grid of interior points (so good to about 0.005).
    """
    x, y = p[:, 0], p[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    perimeter = float(np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1).sum())
    angles = float(interior_angles(p).sum())
    centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
    circum = float(np.linalg.norm(p - centre, axis=1).max())
    g = np.arange(0.0025, LENGTH, 0.005)
    gx, gy = np.meshgrid(g, g[g < HEIGHT])
    q = np.column_stack([gx.ravel(), gy.ravel()])
    a, b = p, np.roll(p, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("qek,ek->qe", q[:, None, :] - a[None], ab) / np.einsum("ek,ek->e", ab, ab), 0, 1)
    dist = np.linalg.norm(q[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2).min(axis=1)
    in_bay = (q[:, 1] > HEIGHT - BAY) & (q[:, 0] > p[5, 0]) & (q[:, 0] < p[4, 0])
    inradius = float(dist[~in_bay].max())
    return {"area": area, "perimeter": perimeter, "angle sum / π": angles / math.pi, "circumradius": circum,
            "inradius": inradius}  # fmt: skip


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="coarser mesh, 9 deformation steps")
    parser.add_argument("--out", type=Path, default=FIGURES, help="directory for the figure")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    degree, h, steps = (3, 0.4, 9) if args.quick else (3, 0.25, 41)
    t0 = time.perf_counter()

    print("invariants        " + "".join(f"{k:>15}" for k in invariants(bay_polygon(S1))))
    for name, s in (("I1", S1), ("I2", S2)):
        inv = invariants(bay_polygon(s))
        print(f"{name} (s = {s})      " + "".join(f"{v:15.6f}" for v in inv.values()))

    def spectrum(s: float, k: int, hh: float = h, mirror: bool = False):
        p = bay_polygon(s)
        if mirror:
            p = np.column_stack([LENGTH - p[:, 0], p[:, 1]])[::-1]
        return compute_spectrum(polygon_mesh(p, h=hh, name=f"bay s={s}"), k=k, degree=degree, bc="dirichlet")

    i1, i2 = spectrum(S1, 50), spectrum(S2, 50)
    i1_fine = spectrum(S1, 50, hh=h / 2)
    mirror = spectrum(5.0 - S1, 50, mirror=True)  # the mirror image of I1, meshed as its own polygon
    print(f"\nP{degree} Dirichlet eigenvalues, h = {h} ({i1.n_dofs} DOFs), mesh area {i1.measure:.10f}")
    print(f"{'':4}{'I1':>12}{'I2':>12}{'diff':>12}{'I1 err est':>12}{'mirror − I1':>13}")
    for j in range(5):
        print(
            f"λ{j + 1:<3}{i1.eigenvalues[j]:12.7f}{i2.eigenvalues[j]:12.7f}"
            f"{abs(i1.eigenvalues[j] - i2.eigenvalues[j]):12.7f}{abs(i1.eigenvalues[j] - i1_fine.eigenvalues[j]):12.2e}"
            f"{abs(mirror.eigenvalues[j] - i1.eigenvalues[j]):13.2e}"
        )
    fp = {nm: fingerprint(s, normalization="slope", n=50) for nm, s in (("I1", i1), ("I2", i2), ("M", mirror))}
    d12 = distance(fp["I1"], fp["I2"])
    dm = distance(fp["I1"], fp["M"])
    print(f"slope-normalized distance (n = 50): I1–I2 {d12:.4g}, I1–mirror(I1) {dm:.3g}  (paper: I1–I2 53.5)")

    grid = np.linspace(S1, S2, steps)
    ev = np.array([spectrum(float(s), 10).eigenvalues for s in grid])
    step_change = np.abs(np.diff(ev, axis=0)).max(axis=0)
    print(f"\ndeformation s = {S1} → {S2} in {steps - 1} steps of {grid[1] - grid[0]:.4f}: shape invariants fixed")
    print("largest change of λ1..λ10 between neighbouring steps: " + " ".join(f"{c:.3f}" for c in step_change))
    print("total change over the deformation:                    " + " ".join(f"{c:.3f}" for c in ev[-1] - ev[0]))
    ds = grid[1] - grid[0]
    slope1 = step_change.max() / ds
    slope2 = np.abs(np.diff(ev[::2], axis=0)).max() / (2 * ds)
    lipschitz = slope1 / slope2
    print(
        f"largest |Δλ|/Δs: {slope1:.2f} at Δs = {ds:.4g}, {slope2:.2f} at Δs = {2 * ds:.4g}; ratio {lipschitz:.2f} "
        "(≈ 1: bounded slope, continuous; a jump would give 2)"
    )
    fig = plot_deformation(grid, ev, args.out / "isovol_polygons.png")
    seconds = time.perf_counter() - t0
    print(f"\nfigure: {fig}\ntotal {seconds:.1f} s")
    return {"I1": i1, "I2": i2, "mirror": mirror, "fine": i1_fine, "d12": d12, "d_mirror": dm, "grid": grid, "ev": ev,
            "lipschitz": lipschitz}  # fmt: skip


def plot_deformation(grid: np.ndarray, ev: np.ndarray, path: Path) -> Path:
    """Eigenvalues against the bay position, with the two polygons drawn as insets."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(9, 4.2))
    ax = fig.add_axes((0.08, 0.12, 0.6, 0.8))
    for j in range(ev.shape[1]):
        ax.plot(grid, ev[:, j], ".-", ms=3, lw=1)
    ax.set_xlabel("bay position s (I1: s = 0.5, I2: s = 2.5)")
    ax.set_ylabel("Dirichlet eigenvalue λ_i")
    ax.set_title("moving the north bay: λ1..λ10 move continuously")
    ax.grid(alpha=0.3)
    for k, (s, name) in enumerate(((S1, "I1"), (S2, "I2"))):
        inset = fig.add_axes((0.72, 0.56 - 0.42 * k, 0.26, 0.34))
        p = bay_polygon(s)
        inset.fill(p[:, 0], p[:, 1], color="tab:blue", alpha=0.35)
        inset.plot(*np.vstack([p, p[:1]]).T, color="tab:blue")
        inset.set_aspect("equal")
        inset.set_axis_off()
        inset.set_title(f"{name}: s = {s}", fontsize=9)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
