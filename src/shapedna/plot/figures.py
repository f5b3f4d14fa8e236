"""Matplotlib figures of spectra, distance matrices and MDS maps, written to PNG/SVG/PDF by extension.

Each ``plot_*`` function takes plain data or result objects, writes the file
and returns what it drew (so that callers and tests can check the figure shows
what it should); :func:`mds_figure` returns the figure itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..solve import Spectrum
from ._backend import pyplot, save
from .labels import place_labels, short_names

__all__ = ["mds_figure", "plot_distance_matrix", "plot_mds", "plot_spectrum"]


def plot_spectrum(spectra: Sequence[Spectrum], path: str | Path, *, labels: Sequence[str] | None = None) -> Path:
    """Eigenvalue against index for each spectrum, with its Weyl line ``λ ≈ 4π i / A`` (surfaces).

    ``labels`` name the spectra in the legend (default: their sources' file names).
    """
    plt = pyplot()
    if labels is not None and len(labels) != len(spectra):
        raise ValueError(f"{len(labels)} labels for {len(spectra)} spectra")
    names = (
        list(labels)
        if labels is not None
        else short_names([s.source or f"spectrum {j + 1}" for j, s in enumerate(spectra)])
    )
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for label, s in zip(names, spectra, strict=True):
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
    return save(fig, path)


def plot_distance_matrix(d: np.ndarray, labels: Sequence[str], path: str | Path, *, title: str = "") -> Path:
    """Heat map of a distance matrix with labelled rows and columns."""
    plt = pyplot()
    d = np.asarray(d)
    fig, ax = plt.subplots(figsize=(1.2 + 0.45 * len(d), 1.0 + 0.45 * len(d)))
    im = ax.imshow(d, cmap="viridis")
    ax.set_xticks(range(len(labels)), labels, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    fig.colorbar(im, ax=ax, label="distance")
    ax.set_title(title or "fingerprint distances")
    return save(fig, path)


def _coincident(coords: np.ndarray, rel: float = 0.01) -> np.ndarray:
    """For each point, the index of the first point within ``rel`` × the plot extent (itself if none)."""
    tol = rel * (float(np.ptp(coords, axis=0).max()) if len(coords) > 1 else 0.0)
    near = np.linalg.norm(coords[:, None, :] - coords[None, :, :], axis=2) <= tol
    return np.argmax(near, axis=1)


def _merged_labels(coords: np.ndarray, labels: Sequence[str], first: np.ndarray) -> list[str]:
    """One label per point, written as "a / b" for the points that coincide on the plot (empty for the others)."""
    merged = [" / ".join(str(labels[j]) for j in np.flatnonzero(first == i)) for i in range(len(coords))]
    return [m if first[i] == i else "" for i, m in enumerate(merged)]


def mds_figure(
    coords: np.ndarray,
    labels: Sequence[str],
    *,
    explained: float | None = None,
    groups: Sequence[str] | None = None,
):
    """Scatter of 2-D MDS coordinates, coloured by group, each point labelled where no label overlaps another.

    Points that fall on one spot (within 1 % of the plot's extent) share one label, "a / b".  Labels are
    placed by :func:`~shapedna.plot.labels.place_labels`; where a cluster leaves no room, points get numbers
    and a key beside the plot.  The legend of the groups is outside the axes, on the right.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    coords = np.asarray(coords, dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    groups = list(groups) if groups is not None else ["shapes"] * len(coords)
    names = list(dict.fromkeys(groups))
    colours = plt.get_cmap("tab10" if len(names) <= 10 else "tab20")
    for j, g in enumerate(names):  # colour and marker both vary, so that 20+ groups stay distinct
        sel = np.array([x == g for x in groups])
        ax.scatter(
            coords[sel, 0], coords[sel, 1], s=30, label=g, color=colours(j % colours.N), marker="os^Dv<>p"[j % 8]
        )
    ax.set_xlabel("MDS axis 1")
    ax.set_ylabel("MDS axis 2")
    frac = f" ({100 * explained:.1f} % of the variance shown)" if explained is not None else ""
    ax.set_title("classical MDS of fingerprints" + frac)
    ax.grid(alpha=0.3)
    ax.margins(0.08)
    ax.set_aspect("equal", adjustable="datalim")
    legend = None
    if len(names) > 1:
        legend = ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, frameon=False)
    key = place_labels(ax, coords, _merged_labels(coords, labels, _coincident(coords)), fontsize=8)
    if key:
        _draw_key(ax, key, legend)
    return fig


def _draw_key(ax, key: list[tuple[int, str]], legend) -> None:
    """The numbered points' labels, right of the axes below the legend."""
    top = 1.0
    if legend is not None:
        ax.figure.canvas.draw()
        top = legend.get_window_extent().transformed(ax.transAxes.inverted()).y0 - 0.05
    lines = "\n".join(f"{n}  {label}" for n, label in key)
    ax.text(1.02, top, lines, transform=ax.transAxes, ha="left", va="top", fontsize=7.5, linespacing=1.4)


def plot_mds(
    coords: np.ndarray,
    labels: Sequence[str],
    path: str | Path,
    *,
    explained: float | None = None,
    groups: Sequence[str] | None = None,
) -> tuple[Path, np.ndarray]:
    """:func:`mds_figure` written to ``path``; returns the path and the plotted points."""
    fig = mds_figure(coords, labels, explained=explained, groups=groups)
    drawn = np.vstack([c.get_offsets() for c in fig.axes[0].collections])
    return save(fig, path), np.asarray(drawn)
