"""The dense path: the lowest eigenpairs of a small problem by LAPACK, shift-inverted.

LAPACK's generalized solver reduces ``A u = λ B u`` with the Cholesky factor
of B, so its errors scale with ``‖A‖ ‖B⁻¹‖``: one sliver (stiffness entries
of 10⁷ on a mass of 10⁻¹⁰) makes them larger than the lowest eigenvalues
(λ0 = 5.6, λ1 = 17.7 for 0 and π² on a 20×20 square).  This path solves the
shift-inverted pencil instead, as the sparse path does: ``B u = ν (A − σB) u``
with ``ν = 1/(λ − σ)``, reduced with the Cholesky factor of the definite
``A − σB``.  The errors of ν are then ``ε ν_max = ε / (λ0 − σ)``, whatever
``‖A‖``; a shift near ``−λ_k`` (:func:`dense_shift`) makes those of ``λ1 … λk``
at most ``≈ 4 ε λ_k``.  :func:`shapedna.solve.pairs.verify_pairs` then checks
the result against an independent sparse factorization.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from .backends import factorize
from .convergence import EigenNoConvergence
from .pairs import fix_signs, verify_pairs
from .spectrum import EigenResult, SolverInfo

__all__ = ["dense_eigenpairs", "dense_shift"]


def dense_shift(a: sp.sparray, b: sp.sparray, k: int) -> float:
    """About ``−λ_k``: ``−(2k/n) · median(A_ii / B_ii)``, the shift that balances the errors of λ1 … λk.

    The typical ratio ``A_ii / B_ii`` estimates the mean eigenvalue of the
    discrete operator (the median, so that one sliver's huge ``A_ii`` does not
    move it), and ``λ_j`` grows about linearly in ``j`` on surfaces
    (``j^(2/3)`` on solids), so ``2k/n`` of it is within a small factor of
    ``λ_k``; the accuracy ``ε (λ_k − σ)² / (λ0 − σ)`` is flat around ``σ = −λ_k``.
    """
    n = a.shape[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = float(np.median(a.diagonal() / b.diagonal()))
    return -2.0 * k / max(n, 1) * scale if scale > 0 else -1e-2


def dense_eigenpairs(
    a: sp.sparray,
    b: sp.sparray,
    k: int,
    *,
    vectors: bool = False,
    tol: float = 1e-6,
    backend: str = "auto",
    t0: float | None = None,
) -> EigenResult:
    """The ``k`` smallest eigenpairs of ``A u = λ B u`` from the dense shift-inverted pencil (see the module docstring).

    Parameters
    ----------
    a, b : sparse (n, n)
        A symmetric positive semi-definite, B symmetric positive definite; converted to dense arrays.
    k : int
        Number of eigenpairs, ``1 ≤ k ≤ n``.
    vectors : bool
        Return eigenvectors, B-orthonormal, with a deterministic sign.
    tol : float
        Residual tolerance of the verification (as for the sparse path).
    backend : str
        Sparse factorization of ``A − σB`` for the verification (see :mod:`shapedna.solve.backends`).
    t0 : float, optional
        ``time.perf_counter()`` at the start of the solve (default: now), for
        ``info.timings["lanczos"]``.

    Returns
    -------
    EigenResult
        With ``info.method == "dense"``, ``info.check == "exact"``, ``info.sigma`` the shift.

    Raises
    ------
    EigenNoConvergence
        LAPACK failed, or the result failed :func:`~shapedna.solve.pairs.verify_pairs`.
    """
    import scipy.linalg as sla

    if t0 is None:
        t0 = time.perf_counter()
    sigma = dense_shift(a, b, k)
    shifted = (a - sigma * b).tocsr()
    # divide and conquer for all eigenpairs: the subset drivers are no faster at these sizes (measured
    # n = 162 … 2562), and ?sygvx's inverse iteration is slower on the clustered spectra of symmetric shapes
    # Fortran order, so that LAPACK works in these arrays instead of copies (32 n² bytes instead of 52 n²)
    try:
        nu, y = sla.eigh(
            b.toarray(order="F"), shifted.toarray(order="F"), driver="gvd", overwrite_a=True, overwrite_b=True
        )
    except (np.linalg.LinAlgError, ValueError) as err:
        raise EigenNoConvergence(f"the dense eigensolver failed: {err}", eigenvalues=np.empty(0)) from err
    nu, y = nu[::-1][:k], y[:, ::-1][:, :k]  # largest ν = 1/(λ − σ): smallest λ
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = sigma + 1.0 / nu
        vec = y / np.sqrt(nu)  # yᵀ(A − σB)y = 1, so uᵀBu = 1
    res = verify_pairs(a, b, factorize(shifted, backend).solve, lam, vec, tol=tol, method="dense")
    info = SolverInfo(
        "dense",
        "lapack",
        sigma,
        k,
        k,
        "exact",
        max_residual=float(res.max()),
        timings={"lanczos": time.perf_counter() - t0},
    )
    return EigenResult(lam, fix_signs(vec) if vectors else None, info)
