"""Matplotlib figures, written to PNG/SVG/PDF by extension, without a display (Agg backend).

Each function takes plain data or result objects, writes the file and
returns what it drew (so that callers and tests can check the figure shows
what it should).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._optional import require
from ..solve import Spectrum

__all__ = ["plot_distance_matrix", "plot_eigenfunction", "plot_mds", "plot_spectrum"]

FORMATS = (".png", ".svg", ".pdf")


def _pyplot():
    mpl = require("matplotlib", extra="plot", purpose="plotting")
    mpl.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"figure file must end in one of {', '.join(FORMATS)}, got {path.name!r}")
    fig.savefig(path, dpi=150, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def plot_spectrum(spectra: Sequence[Spectrum], path: str | Path, *, labels: Sequence[str] | None = None) -> Path:
    """Eigenvalue against index for each spectrum, with its Weyl line ``λ ≈ 4π i / A`` (surfaces)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for j, s in enumerate(spectra):
        label = labels[j] if labels else (s.source or f"spectrum {j + 1}")
        i = np.arange(len(s))
        (line,) = ax.plot(i, s.eigenvalues, "o", ms=3, label=label)
        if s.dim == 2 and np.isfinite(s.measure) and s.measure > 0:
            ax.plot(
                i,
                4 * np.pi * i / s.measure,
                "-",
                color=line.get_color(),
                lw=1,
                alpha=0.7,
                label=f"Weyl line 4πi/A, A = {s.measure:.4g}",
            )
    ax.set_xlabel("index i")
    ax.set_ylabel("eigenvalue λ_i  (1 / length²)")
    ax.set_title("Laplace–Beltrami spectrum")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_distance_matrix(d: np.ndarray, labels: Sequence[str], path: str | Path, *, title: str = "") -> Path:
    """Heat map of a distance matrix with labelled rows and columns."""
    plt = _pyplot()
    d = np.asarray(d)
    fig, ax = plt.subplots(figsize=(1.2 + 0.45 * len(d), 1.0 + 0.45 * len(d)))
    im = ax.imshow(d, cmap="viridis")
    ax.set_xticks(range(len(labels)), labels, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    fig.colorbar(im, ax=ax, label="distance")
    ax.set_title(title or "fingerprint distances")
    return _save(fig, path)


def _coincident(coords: np.ndarray, rel: float = 0.01) -> np.ndarray:
    """For each point, the index of the first point within ``rel`` × the plot extent (itself if none)."""
    tol = rel * (float(np.ptp(coords, axis=0).max()) if len(coords) > 1 else 0.0)
    near = np.linalg.norm(coords[:, None, :] - coords[None, :, :], axis=2) <= tol
    return np.argmax(near, axis=1)


def _merged_labels(coords: np.ndarray, labels: Sequence[str], first: np.ndarray) -> list[str]:
    """One label per point, written as "a / b" for the points that coincide on the plot (empty for the others)."""
    merged = [" / ".join(str(labels[j]) for j in np.flatnonzero(first == i)) for i in range(len(coords))]
    return [m if first[i] == i else "" for i, m in enumerate(merged)]


def plot_mds(
    coords: np.ndarray,
    labels: Sequence[str],
    path: str | Path,
    *,
    explained: float | None = None,
    groups: Sequence[str] | None = None,
) -> tuple[Path, np.ndarray]:
    """Scatter of 2-D MDS coordinates with labels, coloured by group; returns the plotted points.

    Points that fall on one spot (within 1 % of the plot's extent) share one label, "a / b".
    """
    plt = _pyplot()
    coords = np.asarray(coords, dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    groups = list(groups) if groups is not None else ["shapes"] * len(coords)
    first = _coincident(coords)
    names = list(dict.fromkeys(groups))
    colours = plt.get_cmap("tab10" if len(names) <= 10 else "tab20")
    for j, g in enumerate(names):  # colour and marker both vary, so that 20+ groups stay distinct
        sel = np.array([x == g for x in groups])
        ax.scatter(
            coords[sel, 0], coords[sel, 1], s=30, label=g, color=colours(j % colours.N), marker="os^Dv<>p"[j % 8]
        )
    for (x, y), lab in zip(coords, _merged_labels(coords, labels, first), strict=True):
        if lab:
            ax.annotate(lab, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlabel("MDS axis 1")
    ax.set_ylabel("MDS axis 2")
    frac = f" ({100 * explained:.1f} % of the variance shown)" if explained is not None else ""
    ax.set_title("classical MDS of fingerprints" + frac)
    ax.grid(alpha=0.3)
    if len(set(groups)) > 1:
        ax.legend(fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    drawn = np.vstack([c.get_offsets() for c in ax.collections])
    return _save(fig, path), np.asarray(drawn)


def plot_eigenfunction(
    points: np.ndarray, triangles: np.ndarray, values: np.ndarray, path: str | Path, *, title: str = ""
) -> Path:
    """A scalar field on a triangle mesh (vertex values), coloured, from three viewpoints."""
    plt = _pyplot()
    points, triangles, values = np.asarray(points), np.asarray(triangles), np.asarray(values)
    face = values[triangles].mean(axis=1)
    lim = float(np.max(np.abs(values))) or 1.0
    cmap = plt.get_cmap("coolwarm")
    colors = cmap(0.5 + 0.5 * face / lim)
    fig = plt.figure(figsize=(12, 4.2))
    for j, (elev, azim) in enumerate(((20, -60), (20, 60), (80, 0))):
        ax = fig.add_subplot(1, 3, j + 1, projection="3d")
        poly = ax.plot_trisurf(points[:, 0], points[:, 1], points[:, 2], triangles=triangles, linewidth=0)
        poly.set_facecolor(colors)
        ax.view_init(elev=elev, azim=azim)
        ax.set_box_aspect(np.ptp(points, axis=0) + 1e-12)
        ax.set_axis_off()
        ax.set_title(f"view {j + 1} (elev {elev}°, azim {azim}°)", fontsize=8)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(-lim, lim))
    fig.colorbar(sm, ax=fig.axes, shrink=0.6, label="eigenfunction value")
    fig.suptitle(title or "eigenfunction")
    return _save(fig, path)
