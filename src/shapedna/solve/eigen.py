"""The lowest eigenpairs of the generalized problem ``A u = λ B u``.

Shift-invert Lanczos with a single sparse factorization of ``A − σB``, σ < 0
so that the shifted matrix is definite: shapedna's block Lanczos
(:mod:`shapedna.solve.lanczos`, default) or ARPACK through SciPy.

Lanczos may silently miss copies of a multiple eigenvalue (the sphere's
``l(l+1)`` has multiplicity ``2l+1``): in exact arithmetic a Krylov space holds
only one vector of each eigenspace.  shapedna therefore *checks* every result:

``check="deflation"``
    A second, small block Lanczos run on the operator deflated by the
    eigenvectors found (``(I − U Uᵀ B)(A − σB)⁻¹B``), whose dominant
    eigenvalue is the lowest eigenvalue *not* found.  If it lies below the
    k-th, it is added and the check repeats.  Costs a few dozen extra solves
    with the same factor.
``check="inertia"``
    Additionally counts the eigenvalues below a point in the gap above the
    k-th by Sylvester's law of inertia (an LDLᵀ factorization of the
    indefinite ``A − μB``): a proof of completeness, at the price of a second,
    unsymmetric-code factorization.
``check="none"``
    Trust the iteration (what LaPy does with ARPACK).
``check="auto"`` (default)
    For the block method: a block Krylov space started from a random block
    holds every eigenvalue whose multiplicity (exact, or so close that the
    iteration cannot tell the copies apart) does not exceed the block size.
    So if every cluster of computed eigenvalues (relative gaps below
    :data:`CLUSTER_GAP`) is smaller than the block, nothing can be missing;
    if some cluster is as large as the block — a very accurate discretization
    of a sphere has clusters of 2l + 1 nearly equal values, a mesh of several
    identical parts exact multiplicities of any size — the deflation check
    runs.  For ARPACK: always the deflation check.
"""

from __future__ import annotations

import contextlib
import logging
import time

import numpy as np
import scipy.sparse as sp

from ..errors import EigenNoConvergence
from .backends import count_eigenvalues_below, factorize
from .lanczos import block_lanczos
from .spectrum import EigenResult, SolverInfo

__all__ = ["DENSE_LIMIT", "default_shift", "smallest_eigenpairs"]

logger = logging.getLogger(__name__)

#: Problems with at most this many DOFs are solved densely (LAPACK), exactly.
DENSE_LIMIT = 600
#: Beyond DENSE_LIMIT, requests for more than a quarter of the spectrum are still solved densely
#: up to this size; larger problems must ask for at most a third of their DOFs.
DENSE_FALLBACK_LIMIT = 6000
CHECKS = ("auto", "deflation", "inertia", "none")
#: Smallest block size of the block method (more than the dimension 5 of the
#: largest irreducible representation of a finite subgroup of O(3), so exact
#: symmetry multiplicities of a mesh fit in one block).
SAFE_BLOCK = 6
#: Eigenvalues closer than this (relative) count as one cluster for the completeness decision.  It is
#: the residual tolerance of the iteration: eigenvalues further apart are told apart by the residual
#: test itself (measured on the 164k-vertex icosphere: sub-clusters 3e-6 apart were all complete).
CLUSTER_GAP = 1e-6
#: The deflation check first locates the top of the deflated spectrum to this relative accuracy.
LOOSE_VALUE_TOL = 1e-6
#: Restarts allowed to a probe of the deflation check (a tight probe inside a cluster may never settle).
PROBE_RESTARTS = 40
METHODS = ("auto", "block", "arpack", "lobpcg")
#: ``method="auto"`` switches from the factorization (block Lanczos) to LOBPCG with an algebraic
#: multigrid preconditioner (extra ``amg``) when the estimated Cholesky factor would not fit in
#: this many bytes (the machines here have 24 GB; half of it is left for everything else).
FACTOR_MEMORY_LIMIT = 12e9


def default_shift(a: sp.sparray, b: sp.sparray) -> float:
    """A negative shift at about −1 % of the lowest non-zero eigenvalue's scale.

    ``tr(A)/tr(B)`` estimates the mean eigenvalue of the discrete operator,
    which grows like n × (the first non-zero eigenvalue); dividing by n gives a
    scale-invariant shift, so shift-invert works the same for a shape in
    millimetres and in metres.
    """
    n = a.shape[0]
    scale = float(a.diagonal().sum() / b.diagonal().sum()) / max(n, 1)
    return -0.01 * scale if scale > 0 else -1e-2


@contextlib.contextmanager
def _blas_threads(n: int | None):
    """Limit BLAS threads (threadpoolctl, if installed) for ARPACK's small dense work."""
    if n is None:
        yield
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    with threadpool_limits(limits=n, user_api="blas"):
        yield


def _fix_signs(vecs: np.ndarray) -> np.ndarray:
    """Make each vector's largest-magnitude entry positive (a deterministic sign)."""
    idx = np.argmax(np.abs(vecs), axis=0)
    s = np.sign(vecs[idx, np.arange(vecs.shape[1])])
    s[s == 0] = 1
    return vecs * s


def _residuals(a: sp.sparray, b: sp.sparray, lam: np.ndarray, vecs: np.ndarray) -> np.ndarray:
    """Normwise backward errors ``‖Au − λBu‖ / ((‖A‖₁ + |λ| ‖B‖₁) ‖u‖)``."""
    na = float(abs(a).sum(axis=0).max())
    nb = float(abs(b).sum(axis=0).max())
    num = np.linalg.norm(a @ vecs - (b @ vecs) * lam, axis=0)
    return num / ((na + np.abs(lam) * nb) * np.linalg.norm(vecs, axis=0))


def _dense(a, b, k: int, vectors: bool, t0: float) -> EigenResult:
    import scipy.linalg as sla

    # divide and conquer for all eigenpairs: the subset driver (?sygvx) is several times slower on the
    # clustered spectra of symmetric shapes (its inverse iteration re-orthogonalizes every cluster)
    lam, vec = sla.eigh(a.toarray(), b.toarray(), driver="gvd")
    lam, vec = lam[:k], vec[:, :k]
    res = _residuals(a, b, lam, vec)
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
    return EigenResult(lam, _fix_signs(vec) if vectors else None, info)


def smallest_eigenpairs(
    a: sp.sparray,
    b: sp.sparray,
    k: int,
    *,
    method: str = "auto",
    sigma: float | None = None,
    backend: str = "auto",
    check: str = "auto",
    vectors: bool = False,
    tol: float = 1e-6,
    margin: int | None = None,
    block: int | None = None,
    seed: int = 0,
    blas_threads: int | None = 1,
    max_rounds: int = 10,
    maxiter: int | None = None,
    factor_bytes: float | None = None,
) -> EigenResult:
    """The ``k`` smallest eigenpairs of ``A u = λ B u`` (A symmetric PSD, B SPD).

    Parameters
    ----------
    a, b : sparse (n, n)
    k : int
        Number of eigenpairs, ``1 ≤ k ≤ n``.
    method : {"auto", "block", "arpack", "lobpcg"}
        Block shift-invert Lanczos (faster), ARPACK's, or LOBPCG preconditioned
        by smoothed-aggregation AMG (pyamg, extra ``amg``; no factorization,
        memory linear in n).  ``"auto"`` (default) is ``"block"`` unless
        ``factor_bytes`` exceeds :data:`FACTOR_MEMORY_LIMIT`.
    sigma : float, optional
        Shift, below the smallest eigenvalue; default :func:`default_shift`.
    backend : str
        Factorization backend (see :mod:`shapedna.solve.backends`).
    check : {"auto", "deflation", "inertia", "none"}
        Completeness check, see the module docstring.
    vectors : bool
        Return eigenvectors, B-orthonormal (``UᵀBU = I``) with a deterministic sign.
    tol : float
        Relative residual of the shift-inverted eigenpairs,
        ``‖OP x − ν x‖_B ≤ tol · ν``.  Eigenvalue errors are of the order of
        the squared residual over the gap, far below ``tol`` (measured with
        the default 1e-6 against a tol = 1e-14 ARPACK run, k = 50: at most
        2e-12 relative on icospheres of 10k and 41k vertices and the bunny).
    margin : int, optional
        Eigenpairs computed beyond k.  Default 0 for the block method (its
        restarts keep a block of extra Ritz vectors anyway) and
        ``max(4, k // 10)`` for ARPACK (so that the top cluster is resolved)
        and for the inertia check (which needs a gap above λ_k).
    block : int, optional
        Block size of the block method (default 12, at most about k/2).
    seed : int
        Seed of the start vector/block; same input and seed give the same output.
    blas_threads : int or None
        BLAS threads during the iteration (1 is fastest on small, busy
        machines; ``None`` leaves the setting alone).  Needs threadpoolctl.
    max_rounds : int
        Deflation rounds before giving up.
    maxiter : int, optional
        Restart limit (block: thick restarts, default 200; ARPACK: SciPy's default; LOBPCG: 500 iterations).
    factor_bytes : float, optional
        The caller's estimate of the Cholesky factor's size (see
        :func:`shapedna.solve.memory.cholesky_bytes`), for ``method="auto"``.

    Raises
    ------
    ValueError
        Bad k, method, check or backend.
    EigenNoConvergence
        The iteration did not converge, or the check could not complete the
        spectrum; carries what did converge.
    """
    n = a.shape[0]
    if check not in CHECKS:
        raise ValueError(f"check must be one of {', '.join(CHECKS)}, got {check!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not 1 <= k <= n:
        raise ValueError(
            f"cannot compute {k} eigenvalues of a problem with {n} degrees of freedom; "
            f"ask for at most {n} (or refine the mesh / raise the degree)"
        )
    t0 = time.perf_counter()
    if n <= DENSE_LIMIT or (k >= n // 4 and n <= DENSE_FALLBACK_LIMIT):
        return _dense(a, b, k, vectors, t0)
    if method == "auto":
        method = "lobpcg" if factor_bytes is not None and factor_bytes > FACTOR_MEMORY_LIMIT else "block"
        if method == "lobpcg":
            logger.info("factor would need ~%.1f GB: LOBPCG with AMG instead of a factorization", factor_bytes / 1e9)
    if method == "lobpcg":
        return _lobpcg(a, b, k, tol=tol, seed=seed, vectors=vectors, maxiter=maxiter or 500, t0=t0)
    if k > n // 3:
        raise ValueError(
            f"{k} eigenvalues is more than a third of the {n} degrees of freedom; shift-invert Lanczos is "
            f"meant for the low end of the spectrum: ask for at most {n // 3} or refine the mesh"
        )

    sigma = default_shift(a, b) if sigma is None else float(sigma)
    if margin is None:  # the inertia count needs computed eigenvalues above λ_k to find a gap
        margin = 0 if method == "block" and check != "inertia" else max(4, k // 10)
    nev = min(k + margin, n // 3)
    block_size = _block_params(nev, n, block)[0]
    fac = factorize((a - sigma * b).tocsr(), backend)
    t_fac = time.perf_counter() - t0
    solves = [0]

    def counted(x: np.ndarray) -> np.ndarray:
        solves[0] += 1 if x.ndim == 1 else x.shape[1]
        return fac.solve(x)

    t1 = time.perf_counter()
    with _blas_threads(blas_threads):
        if method == "block":
            lam, vec = _run_block(counted, b, sigma, nev, k, tol, seed, block, maxiter)
        else:
            lam, vec = _run_arpack(counted, a, b, sigma, nev, k, tol, seed, maxiter, vectors)
        t_lan = time.perf_counter() - t1
        t2 = time.perf_counter()
        if check == "auto":
            check = "deflation" if method == "arpack" or _largest_cluster(lam[:k]) >= block_size else "none"
        recovered = 0
        count = point = None
        if check != "none":
            lam, vec, recovered = _deflation_check(b, sigma, counted, lam, vec, k, tol, seed, max_rounds)
        if check == "inertia":
            count, point = _inertia_check(a, b, lam, k)
            if count is not None and count > np.count_nonzero(lam < point):
                lam, vec, more = _deflation_check(
                    b, sigma, counted, lam, vec, k, tol, seed + 1, max_rounds, limit=point
                )
                recovered += more
            if count is not None and count != np.count_nonzero(lam < point):
                raise EigenNoConvergence(
                    f"inertia says {count} eigenvalues lie below {point:.6g}, the solver found "
                    f"{np.count_nonzero(lam < point)}",
                    eigenvalues=lam[:k],
                )
        t_chk = time.perf_counter() - t2
    lam, vec = lam[:k], vec[:, :k]
    res = _residuals(a, b, lam, vec)
    info = SolverInfo(
        "block-lanczos" if method == "block" else "arpack",
        fac.backend,
        sigma,
        k,
        nev,
        check,
        n_recovered=recovered,
        inertia_count=count,
        inertia_point=point,
        n_solves=solves[0],
        max_residual=float(res.max()),
        timings={"factorize": t_fac, "lanczos": t_lan, "check": t_chk},
    )
    if recovered:
        logger.warning("completeness check recovered %d eigenvalue(s) that Lanczos had missed", recovered)
    return EigenResult(lam, _fix_signs(vec) if vectors else None, info)


def _lobpcg(a, b, k: int, *, tol: float, seed: int, vectors: bool, maxiter: int, t0: float) -> EigenResult:
    """LOBPCG on ``A − σB`` (SPD) preconditioned by smoothed-aggregation AMG; memory linear in n.

    The block holds ``k`` plus a margin (``max(8, k/2)``): LOBPCG converges
    at the rate of the gap to the first eigenvalue *outside* the block, and
    a block larger than the top cluster keeps that cluster complete.
    """
    from scipy.sparse.linalg import LinearOperator, lobpcg

    from .._optional import require

    pyamg = require("pyamg", extra="amg", purpose="the iterative eigensolver for very large problems")
    n = a.shape[0]
    sigma = default_shift(a, b)
    shifted = (a - sigma * b).tocsr()
    ml = pyamg.smoothed_aggregation_solver(shifted, symmetry="symmetric", max_coarse=500)
    t_setup = time.perf_counter() - t0
    prec = ml.aspreconditioner(cycle="V")
    m_op = LinearOperator((n, n), matvec=prec.matvec, matmat=lambda x: np.column_stack([prec @ c for c in x.T]))
    block = min(k + max(8, k // 2), n // 3)
    x0 = np.random.default_rng(seed).uniform(-1.0, 1.0, (n, block))
    t1 = time.perf_counter()
    # LOBPCG's tolerance is on ‖r‖ / ‖x‖-ish scaled residuals; eigenvalue errors go like its square
    import warnings

    with warnings.catch_warnings():  # convergence is judged below by the backward errors, not by LOBPCG's warning
        warnings.simplefilter("ignore", UserWarning)
        lam, vec, hist = lobpcg(
            shifted,
            x0,
            B=b,
            M=m_op,
            largest=False,
            tol=tol * np.sqrt(abs(sigma)),
            maxiter=maxiter,
            retResidualNormsHistory=True,
        )
    order = np.argsort(lam)
    lam, vec = lam[order] + sigma, vec[:, order]
    res = _residuals(a, b, lam[:k], vec[:, :k])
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
            eigenvalues=lam[:k][res < 1e-6],
        )
    return EigenResult(lam[:k], _fix_signs(vec[:, :k]) if vectors else None, info)


def _largest_cluster(lam: np.ndarray) -> int:
    """Size of the largest group of eigenvalues with relative gaps below CLUSTER_GAP."""
    if len(lam) < 2:
        return len(lam)
    scale = np.maximum(np.abs(lam[1:]), 1e-12 * np.abs(lam).max())
    breaks = np.flatnonzero(np.diff(lam) > CLUSTER_GAP * scale)
    sizes = np.diff(np.concatenate([[-1], breaks, [len(lam) - 1]]))
    return int(sizes.max())


def _block_params(nev: int, n: int, block: int | None) -> tuple[int, int]:
    bs = block or min(8, max(SAFE_BLOCK, nev // 4))
    basis = min(max(3 * nev, nev + 6 * bs), n // 2)
    return bs, basis


def _run_block(solve, b, sigma, nev, k, tol, seed, block, maxiter):
    n = b.shape[0]
    bs, basis = _block_params(nev, n, block)
    res = block_lanczos(
        solve, b, nev, block=bs, basis=basis, tol=tol, seed=seed, buffer=nev - k, max_restarts=maxiter or 200
    )
    lam = sigma + 1.0 / res.nu
    order = np.argsort(lam)
    lam, vec = lam[order], res.x[:, order]
    if not res.converged:
        good = res.residuals[order] <= tol
        raise EigenNoConvergence(
            f"block Lanczos converged to {int(good.sum())} of {nev} eigenpairs after {res.n_restarts} restarts; "
            "try a larger margin, block or tolerance",
            eigenvalues=lam[good],
            eigenvectors=vec[:, good],
        )
    return lam, vec


def _run_arpack(solve, a, b, sigma, nev, k, tol, seed, maxiter, vectors):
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


def _deflation_check(b, sigma, solve, lam, vec, k, tol, seed, max_rounds, limit=None):
    """Add eigenpairs missing below ``limit`` (default: the current λ_k) by deflated block Lanczos.

    A short run locates the top of the deflated operator's spectrum (Ritz
    values of the dominant end converge quickly, even inside clusters); only
    if it lies below the bound are the missing eigenpairs computed to full
    accuracy and added.  Returns the completed (sorted) eigenvalues and
    vectors and how many were added.
    """
    n = b.shape[0]
    added = 0
    for rnd in range(max_rounds):
        nchk = min(4, n - vec.shape[1] - 16)
        if nchk < 1:
            return lam, vec, added
        deflate = (vec, b @ vec)
        bound = lam[min(k, len(lam)) - 1] if limit is None else limit
        # locate the top of the deflated spectrum loosely first, tightly only if it is close to the bound
        for value_tol in (LOOSE_VALUE_TOL, 1e-11):
            probe = block_lanczos(
                solve,
                b,
                1,
                block=nchk,
                basis=8 * nchk,
                tol=tol,
                seed=seed + 1000 + rnd,
                deflate=deflate,
                value_tol=value_tol,
                max_restarts=PROBE_RESTARTS,
            )
            if not probe.converged:
                if value_tol < LOOSE_VALUE_TOL:
                    # the loose probe put the lowest missing eigenvalue, if any, within ~1e-5 of λ_k: inside
                    # the cluster at the top, where adding a copy moves no value by more than that
                    logger.info("completeness: the top cluster at %.10g is complete to ~1e-5 relative", bound)
                    return lam, vec, added
                raise EigenNoConvergence("the completeness check did not converge", eigenvalues=lam[:k])
            top = sigma + 1.0 / probe.nu[0]  # ≥ the lowest eigenvalue not yet found
            if top >= bound * (1 + 10 * value_tol) or top < bound * (1 - 1e-9):
                break
        if top >= bound * (1 - 1e-9):
            return lam, vec, added
        # something is missing: compute the missing eigenpairs properly
        res = block_lanczos(
            solve, b, nchk, block=nchk, basis=10 * nchk, tol=tol, seed=seed + 2000 + rnd, deflate=deflate
        )
        mu = sigma + 1.0 / res.nu
        new = np.flatnonzero((mu < bound - 1e-9 * abs(bound)) & (res.residuals <= tol))
        if not res.converged and len(new) == 0:
            raise EigenNoConvergence(
                "the completeness check could not converge a missing eigenpair", eigenvalues=lam[:k]
            )
        lam = np.concatenate([lam, mu[new]])
        vec = np.concatenate([vec, res.x[:, new]], axis=1)
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        added += len(new)
        logger.info("deflation round %d: added eigenvalue(s) %s", rnd, np.array2string(mu[new], precision=8))
    raise EigenNoConvergence(
        f"the completeness check was still finding missing eigenvalues after {max_rounds} rounds",
        eigenvalues=lam[:k],
    )


def _inertia_check(a, b, lam: np.ndarray, k: int) -> tuple[int | None, float | None]:
    """Count eigenvalues below a point in the first clear gap above λ_k."""
    above = lam[k - 1 :]
    if len(above) < 2:
        return None, None
    gaps = np.diff(above) / np.maximum(np.abs(above[1:]), 1e-300)
    if not np.any(gaps > 1e-6):
        return None, None
    j = int(np.argmax(gaps > 1e-6))
    point = 0.5 * (above[j] + above[j + 1])
    count = count_eigenvalues_below(a, b, point)
    if count is None:
        logger.warning("inertia check unavailable for this matrix (SuperLU pivoted); deflation check only")
    return count, point
