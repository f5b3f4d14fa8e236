"""The dense path: the lowest eigenpairs of a small problem by LAPACK, exactly."""

from __future__ import annotations

import time

import scipy.sparse as sp

from .pairs import backward_errors, fix_signs
from .spectrum import EigenResult, SolverInfo

__all__ = ["dense_eigenpairs"]


def dense_eigenpairs(
    a: sp.sparray, b: sp.sparray, k: int, *, vectors: bool = False, t0: float | None = None
) -> EigenResult:
    """The ``k`` smallest eigenpairs of ``A u = λ B u`` from a dense generalized eigensolver.

    Parameters
    ----------
    a, b : sparse (n, n)
        A symmetric, B symmetric positive definite; converted to dense arrays.
    k : int
        Number of eigenpairs, ``1 ≤ k ≤ n``.
    vectors : bool
        Return eigenvectors, B-orthonormal, with a deterministic sign.
    t0 : float, optional
        ``time.perf_counter()`` at the start of the solve (default: now), for
        ``info.timings["lanczos"]``.

    Returns
    -------
    EigenResult
        With ``info.method == "dense"``, ``info.check == "exact"``.
    """
    import scipy.linalg as sla

    if t0 is None:
        t0 = time.perf_counter()
    # divide and conquer for all eigenpairs: the subset driver (?sygvx) is several times slower on the
    # clustered spectra of symmetric shapes (its inverse iteration re-orthogonalizes every cluster)
    lam, vec = sla.eigh(a.toarray(), b.toarray(), driver="gvd")
    lam, vec = lam[:k], vec[:, :k]
    res = backward_errors(a, b, lam, vec)
    info = SolverInfo(
        "dense",
        "lapack",
        0.0,
        k,
        k,
        "exact",
        max_residual=float(res.max()),
        timings={"lanczos": time.perf_counter() - t0},
    )
    return EigenResult(lam, fix_signs(vec) if vectors else None, info)
