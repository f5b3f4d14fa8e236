"""What every solver path does to the eigenpairs it computed: backward errors and a deterministic sign."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["backward_errors", "fix_signs"]


def backward_errors(a: sp.sparray, b: sp.sparray, lam: np.ndarray, vecs: np.ndarray) -> np.ndarray:
    """Normwise backward errors of eigenpairs of ``A u = λ B u``.

    Parameters
    ----------
    a, b : sparse (n, n)
    lam : (m,) array
        Eigenvalues.
    vecs : (n, m) array
        Eigenvectors (columns).

    Returns
    -------
    (m,) array
        ``‖Au − λBu‖ / ((‖A‖₁ + |λ| ‖B‖₁) ‖u‖)`` for each pair.
    """
    na = float(abs(a).sum(axis=0).max())
    nb = float(abs(b).sum(axis=0).max())
    num = np.linalg.norm(a @ vecs - (b @ vecs) * lam, axis=0)
    return num / ((na + np.abs(lam) * nb) * np.linalg.norm(vecs, axis=0))


def fix_signs(vecs: np.ndarray) -> np.ndarray:
    """Make each vector's (column's) largest-magnitude entry positive: a deterministic sign."""
    idx = np.argmax(np.abs(vecs), axis=0)
    s = np.sign(vecs[idx, np.arange(vecs.shape[1])])
    s[s == 0] = 1
    return vecs * s
