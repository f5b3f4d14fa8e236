"""Classical multidimensional scaling (principal coordinate analysis) of a distance matrix."""

from __future__ import annotations

import numpy as np

__all__ = ["classical_mds"]


def classical_mds(d: np.ndarray, dim: int = 2) -> tuple[np.ndarray, float]:
    """Coordinates whose Euclidean distances best reproduce ``d`` (Torgerson's classical MDS).

    Parameters
    ----------
    d : (m, m) symmetric array of distances
    dim : int
        Embedding dimension.

    Returns
    -------
    coords : (m, dim) array
        Centred coordinates along the principal axes (largest first).
    explained : float
        Fraction of the total positive "variance" (eigenvalues of the doubly
        centred matrix ``−½ J D² J``) that the ``dim`` axes carry; 1 when the
        distances are Euclidean in ``dim`` dimensions.
    """
    d = np.asarray(d, dtype=np.float64)
    m = len(d)
    if d.shape != (m, m) or not np.allclose(d, d.T, rtol=1e-10, atol=1e-12 * max(d.max(), 1e-300)):
        raise ValueError(f"MDS needs a symmetric square distance matrix, got shape {d.shape}")
    j = np.eye(m) - 1.0 / m
    g = -0.5 * j @ (d * d) @ j
    w, v = np.linalg.eigh(0.5 * (g + g.T))
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    pos = w[w > 0]
    top = np.maximum(w[:dim], 0.0)
    coords = v[:, :dim] * np.sqrt(top)
    # deterministic signs: the largest |coordinate| of each axis is positive
    idx = np.argmax(np.abs(coords), axis=0)
    coords *= np.where(coords[idx, np.arange(coords.shape[1])] < 0, -1.0, 1.0)
    explained = float(top.sum() / pos.sum()) if pos.size else 0.0
    return coords, explained
