"""ARPACK's shift-invert Lanczos (``method="arpack"`` of :func:`~shapedna.solve.smallest_eigenpairs`)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from .convergence import EigenNoConvergence

__all__ = ["arpack_eigenpairs"]


def arpack_eigenpairs(
    solve: Callable[[np.ndarray], np.ndarray],
    a: sp.sparray,
    b: sp.sparray,
    sigma: float,
    nev: int,
    *,
    tol: float,
    seed: int,
    maxiter: int | None,
    vectors: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """``nev`` eigenpairs by ARPACK in shift-invert mode, ascending; raises EigenNoConvergence with the converged.

    ``solve`` applies ``(A − σB)⁻¹``; ``vectors`` says whether the error carries the converged vectors.
    """
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh

    n = a.shape[0]
    op = LinearOperator((n, n), matvec=solve, dtype=np.float64)
    v0 = np.random.default_rng(seed).uniform(-1.0, 1.0, n)
    ncv = min(n - 1, max(2 * nev + 1, nev + 20))
    try:
        lam, vec = eigsh(a, nev, b, sigma=sigma, which="LM", OPinv=op, v0=v0, tol=tol, ncv=ncv, maxiter=maxiter)
    except ArpackNoConvergence as err:
        order = np.argsort(err.eigenvalues)
        raise EigenNoConvergence(
            f"ARPACK converged to {len(err.eigenvalues)} of {nev} eigenpairs; try a larger margin, "
            "a different seed or a looser tolerance",
            eigenvalues=np.asarray(err.eigenvalues)[order],
            eigenvectors=np.asarray(err.eigenvectors)[:, order] if vectors else None,
        ) from err
    order = np.argsort(lam)
    return lam[order], vec[:, order]
