"""Distances between fingerprints, and the pairwise distance matrix of many.

``"log-rms"`` (default), ``sqrt(mean_i (log a_i − log b_i)²)``: the RMS relative
difference for small ones, comparable between fingerprints of different lengths,
and the distance of the same-shape rule (:mod:`shapedna.fingerprint.decision`);
``"euclidean"`` and ``"p-norm"`` (``‖a − b‖_p``), the symmetric
``"hausdorff"`` distance between the two *sets* of values, the
``"correlation"`` distance ``1 − r`` (Pearson), and ``"wesd"``, a weighted
spectral distance after Konukoglu et al. (2013),
``(Σ_i (|a_i − b_i| / (a_i b_i))^p)^(1/p)``: with Weyl growth ``a_i ~ i`` its
terms fall like ``1/i²·|Δ|`` and the sum converges as n grows, so long
fingerprints do not drown in their high, less accurate eigenvalues.
"""

from __future__ import annotations

import numpy as np

from .model import Fingerprint

__all__ = ["DEFAULT_DISTANCE", "DISTANCES", "distance", "distance_matrix"]

DISTANCES = ("log-rms", "euclidean", "p-norm", "hausdorff", "correlation", "wesd")
#: The default distance of every ranking (``db query``, ``identify``, ``compare``, ``mds``).
DEFAULT_DISTANCE = "log-rms"


def _values(x: Fingerprint | np.ndarray) -> np.ndarray:
    return np.asarray(x.values if isinstance(x, Fingerprint) else x, dtype=np.float64)


def distance_matrix(
    a: np.ndarray | list, b: np.ndarray | list | None = None, *, method: str = "euclidean", p: float = 2.0
) -> np.ndarray:
    """Distances between the rows of ``a`` ``(m, n)`` and of ``b`` ``(k, n)`` (default ``a``), vectorized.

    Rows may be fingerprints or arrays; all must have the same length.
    """
    if method not in DISTANCES:
        raise ValueError(f"unknown distance {method!r}; choose from {', '.join(DISTANCES)}")
    x = np.atleast_2d(np.array([_values(r) for r in a]) if isinstance(a, list) else np.asarray(a, dtype=float))
    y = (
        x
        if b is None
        else np.atleast_2d(np.array([_values(r) for r in b]) if isinstance(b, list) else np.asarray(b, float))
    )
    if x.shape[1] != y.shape[1]:
        raise ValueError(
            f"fingerprints of different lengths ({x.shape[1]} and {y.shape[1]}); truncate them to the same n"
        )
    if method == "log-rms":  # direct differences (no cancellation), in row blocks of about 4M values
        with np.errstate(divide="ignore", invalid="ignore"):
            lx, ly = np.log(x), np.log(y)
        out = np.empty((len(x), len(y)))
        step = max(1, 4_000_000 // max(1, len(y) * x.shape[1]))
        for lo in range(0, len(x), step):
            diff = lx[lo : lo + step, None, :] - ly[None, :, :]
            out[lo : lo + step] = np.sqrt(np.mean(diff * diff, axis=2))
        return out
    if method == "euclidean" or (method == "p-norm" and p == 2):
        d2 = (x * x).sum(1)[:, None] + (y * y).sum(1)[None, :] - 2 * x @ y.T
        out = np.sqrt(np.maximum(d2, 0.0))
        # refine the cancellation-prone small distances exactly
        small = out < 1e-6 * np.sqrt(np.maximum((x * x).sum(1)[:, None], (y * y).sum(1)[None, :]))
        if small.any():
            i, j = np.nonzero(small)
            out[i, j] = np.linalg.norm(x[i] - y[j], axis=1)
        return out
    if method == "p-norm":
        return (np.abs(x[:, None, :] - y[None, :, :]) ** p).sum(-1) ** (1.0 / p)
    if method == "wesd":
        w = np.abs(x[:, None, :] - y[None, :, :]) / (x[:, None, :] * y[None, :, :])
        return (w**p).sum(-1) ** (1.0 / p)
    if method == "correlation":
        xc = x - x.mean(1, keepdims=True)
        yc = y - y.mean(1, keepdims=True)
        xn = xc / np.linalg.norm(xc, axis=1, keepdims=True)
        yn = yc / np.linalg.norm(yc, axis=1, keepdims=True)
        return np.clip(1.0 - xn @ yn.T, 0.0, 2.0)
    # symmetric Hausdorff distance between value sets, by nearest neighbours in the sorted other set
    xs, ys = np.sort(x, axis=1), np.sort(y, axis=1)
    out = np.empty((len(x), len(y)))
    for i in range(len(x)):
        d = np.abs(xs[i][None, :, None] - ys[:, None, :])  # (k, n, n)
        out[i] = np.maximum(d.min(axis=2).max(axis=1), d.min(axis=1).max(axis=1))
    return out


def distance(
    a: Fingerprint | np.ndarray, b: Fingerprint | np.ndarray, *, method: str = DEFAULT_DISTANCE, p: float = 2.0
) -> float:
    """Distance between two fingerprints (see the module docstring)."""
    return float(distance_matrix(_values(a)[None], _values(b)[None], method=method, p=p)[0, 0])
