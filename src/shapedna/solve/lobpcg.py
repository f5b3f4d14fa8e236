"""The eigensolver without a factorization: LOBPCG preconditioned by algebraic multigrid.

For problems whose sparse Cholesky factor would not fit in memory
(``method="lobpcg"``, or ``method="auto"`` beyond
:data:`shapedna.solve.eigen.FACTOR_MEMORY_LIMIT`); memory is linear in n.
Needs pyamg (extra ``amg``).
"""

from __future__ import annotations

import time
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp

from .._optional import require
from .convergence import EigenNoConvergence, converged_prefix
from .pairs import backward_errors, fix_signs
from .spectrum import EigenResult, SolverInfo

if TYPE_CHECKING:
    from scipy.sparse.linalg import LinearOperator

__all__ = ["lobpcg_eigenpairs"]


def lobpcg_eigenpairs(
    a: sp.sparray,
    b: sp.sparray,
    k: int,
    *,
    sigma: float,
    tol: float = 1e-6,
    seed: int = 0,
    vectors: bool = False,
    maxiter: int = 500,
    t0: float | None = None,
) -> EigenResult:
    """The ``k`` smallest eigenpairs by LOBPCG on ``A − σB`` (SPD), preconditioned by smoothed-aggregation AMG.

    The block holds ``k`` plus a margin (``max(8, k/2)``): LOBPCG converges
    at the rate of the gap to the first eigenvalue *outside* the block, and
    a block larger than the top cluster keeps that cluster complete.  No
    completeness check is run (``info.check == "none"``).

    Parameters
    ----------
    a, b : sparse (n, n)
        A symmetric PSD, B SPD.
    k : int
        Number of eigenpairs.
    sigma : float
        Shift below the smallest eigenvalue (:func:`shapedna.solve.eigen.default_shift`).
    tol : float
        LOBPCG's tolerance is ``tol · √|σ|``.
    seed : int
        Seed of the random start block.
    vectors : bool
        Return eigenvectors, B-orthonormal, with a deterministic sign.
    maxiter : int
        LOBPCG iterations.
    t0 : float, optional
        ``time.perf_counter()`` at the start of the solve (default: now); the
        AMG setup is timed from it.

    Raises
    ------
    MissingDependencyError
        pyamg is not installed.
    EigenNoConvergence
        Some backward error is 1e-6 or more after ``maxiter`` iterations;
        carries the lowest eigenvalues that converged, up to the first that did not.
    """
    if t0 is None:
        t0 = time.perf_counter()
    pyamg = require("pyamg", extra="amg", purpose="the iterative eigensolver for very large problems")
    n = a.shape[0]
    shifted = (a - sigma * b).tocsr()
    ml = pyamg.smoothed_aggregation_solver(shifted, symmetry="symmetric", max_coarse=500)
    t_setup = time.perf_counter() - t0
    m_op = _v_cycle_operator(ml, n)
    block = min(k + max(8, k // 2), n // 3)
    x0 = np.random.default_rng(seed).uniform(-1.0, 1.0, (n, block))
    t1 = time.perf_counter()
    # LOBPCG's tolerance is on ‖r‖ / ‖x‖-ish scaled residuals; eigenvalue errors go like its square
    lam, vec, hist = _quiet_lobpcg(shifted, b, m_op, x0, tol=tol * np.sqrt(abs(sigma)), maxiter=maxiter)
    order = np.argsort(lam)
    lam, vec = lam[order] + sigma, vec[:, order]
    res = backward_errors(a, b, lam[:k], vec[:, :k])
    info = SolverInfo(
        "lobpcg-amg",
        "pyamg",
        sigma,
        k,
        block,
        "none",
        n_solves=len(hist),
        max_residual=float(res.max()),
        timings={"factorize": t_setup, "lanczos": time.perf_counter() - t1},
    )
    if not np.all(res < 1e-6):
        raise EigenNoConvergence(
            f"LOBPCG did not converge in {maxiter} iterations (largest backward error {res.max():.1e}); "
            "raise maxiter or use the factorization (method='block')",
            eigenvalues=lam[: converged_prefix(res[:k] < 1e-6)],
        )
    return EigenResult(lam[:k], fix_signs(vec[:, :k]) if vectors else None, info)


def _v_cycle_operator(ml: Any, n: int) -> LinearOperator:
    """One AMG V-cycle of the multilevel solver ``ml`` as a preconditioner for vectors and blocks."""
    from scipy.sparse.linalg import LinearOperator

    prec = ml.aspreconditioner(cycle="V")
    return LinearOperator((n, n), matvec=prec.matvec, matmat=lambda x: np.column_stack([prec @ c for c in x.T]))


def _quiet_lobpcg(
    shifted: sp.csr_array, b: sp.sparray, m_op: LinearOperator, x0: np.ndarray, *, tol: float, maxiter: int
) -> tuple[np.ndarray, np.ndarray, list]:
    """SciPy's LOBPCG for the smallest eigenpairs of ``shifted x = μ B x``: values, vectors, residual history."""
    from scipy.sparse.linalg import lobpcg

    with warnings.catch_warnings():  # convergence is judged by the backward errors, not by LOBPCG's warning
        warnings.simplefilter("ignore", UserWarning)
        return lobpcg(shifted, x0, B=b, M=m_op, largest=False, tol=tol, maxiter=maxiter, retResidualNormsHistory=True)
