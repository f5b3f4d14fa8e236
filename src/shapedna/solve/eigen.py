"""The lowest eigenpairs of the generalized problem ``A u = λ B u``.

Shift-invert Lanczos (ARPACK through SciPy) with a single sparse
factorization of ``A − σB``, σ < 0 so that the shifted matrix is definite.

Lanczos may silently miss copies of a multiple eigenvalue (the sphere's
``l(l+1)`` has multiplicity ``2l+1``): in exact arithmetic a Krylov space holds
only one vector of each eigenspace.  shapedna therefore *checks* every result:

``check="deflation"`` (default)
    A second Lanczos run on the operator deflated by the eigenvectors found
    (``(I − U Uᵀ B)(A − σB)⁻¹B``), whose dominant eigenvalue is the lowest
    eigenvalue *not* found.  If it lies below the k-th, it is added and the
    check repeats.  Costs a few dozen extra solves with the same factor.
``check="inertia"``
    Additionally counts the eigenvalues below a point in the gap above the
    k-th by Sylvester's law of inertia (an LDLᵀ factorization of the
    indefinite ``A − μB``): a proof of completeness, at the price of a second,
    unsymmetric-code factorization.
``check="none"``
    Trust ARPACK (not recommended: it is what LaPy does).
"""

from __future__ import annotations

import contextlib
import logging
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh

from ..errors import EigenNoConvergence
from .backends import count_eigenvalues_below, factorize

__all__ = ["DENSE_LIMIT", "EigenResult", "SolverInfo", "default_shift", "smallest_eigenpairs"]

logger = logging.getLogger(__name__)

#: Problems with at most this many DOFs are solved densely (LAPACK), exactly.
DENSE_LIMIT = 600
CHECKS = ("deflation", "inertia", "none")


@dataclass(frozen=True)
class SolverInfo:
    """How a spectrum was computed.

    Attributes
    ----------
    method : str
        ``"shift-invert-lanczos"`` or ``"dense"``.
    backend : str
        Factorization backend.
    sigma : float
        The shift.
    n_requested : int
        k.
    n_computed : int
        Eigenpairs computed in the main run (k plus the margin).
    check : str
        Completeness check used.
    n_recovered : int
        Eigenvalues the check found missing from the main run (and added).
    inertia_count : int or None
        Eigenvalues below ``inertia_point`` by Sylvester's law, if counted.
    inertia_point : float or None
    n_solves : int
        Applications of the factorization.
    max_residual : float
        Largest normwise backward error ``‖Au − λBu‖ / ((‖A‖₁ + |λ| ‖B‖₁) ‖u‖)``.
    timings : dict
        Seconds per phase: ``factorize``, ``lanczos``, ``check``.
    """

    method: str
    backend: str
    sigma: float
    n_requested: int
    n_computed: int
    check: str
    n_recovered: int = 0
    inertia_count: int | None = None
    inertia_point: float | None = None
    n_solves: int = 0
    max_residual: float = float("nan")
    timings: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class EigenResult:
    """Eigenvalues (ascending), optional B-orthonormal eigenvectors (columns), and solver info."""

    eigenvalues: np.ndarray
    eigenvectors: np.ndarray | None
    info: SolverInfo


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
    lam, vec = sla.eigh(a.toarray(), b.toarray(), subset_by_index=[0, k - 1])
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
    sigma: float | None = None,
    backend: str = "auto",
    check: str = "deflation",
    vectors: bool = False,
    tol: float = 1e-11,
    margin: int | None = None,
    seed: int = 0,
    blas_threads: int | None = 1,
    max_rounds: int = 10,
    maxiter: int | None = None,
) -> EigenResult:
    """The ``k`` smallest eigenpairs of ``A u = λ B u`` (A symmetric PSD, B SPD).

    Parameters
    ----------
    a, b : sparse (n, n)
    k : int
        Number of eigenpairs, ``1 ≤ k ≤ n``.
    sigma : float, optional
        Shift, below the smallest eigenvalue; default :func:`default_shift`.
    backend : str
        Factorization backend (see :mod:`shapedna.solve.backends`).
    check : {"deflation", "inertia", "none"}
        Completeness check, see the module docstring.
    vectors : bool
        Return eigenvectors, B-orthonormal (``UᵀBU = I``) with a deterministic sign.
    tol : float
        ARPACK's relative accuracy of the shift-inverted eigenvalues.
    margin : int, optional
        Eigenpairs computed beyond k (default ``max(4, k // 10)``), so that the
        top cluster is resolved and the check has a reference above λ_k.
    seed : int
        Seed of the start vector; same input and seed give the same output.
    blas_threads : int or None
        BLAS threads during Lanczos (1 is fastest on small machines; ``None``
        leaves the setting alone).  Needs threadpoolctl to take effect.
    max_rounds : int
        Deflation rounds before giving up.
    maxiter : int, optional
        ARPACK's restart limit (default: SciPy's, ``10 n``).

    Raises
    ------
    ValueError
        Bad k, check or backend.
    EigenNoConvergence
        ARPACK did not converge, or the check could not complete the spectrum;
        carries what did converge.
    """
    n = a.shape[0]
    if check not in CHECKS:
        raise ValueError(f"check must be one of {', '.join(CHECKS)}, got {check!r}")
    if not 1 <= k <= n:
        raise ValueError(
            f"cannot compute {k} eigenvalues of a problem with {n} degrees of freedom; "
            f"ask for at most {n} (or refine the mesh / raise the degree)"
        )
    t0 = time.perf_counter()
    if n <= DENSE_LIMIT or k >= n - 1:
        return _dense(a, b, k, vectors, t0)

    sigma = default_shift(a, b) if sigma is None else float(sigma)
    margin = max(4, k // 10) if margin is None else int(margin)
    nev = min(k + margin, n - 2)
    ncv = min(n - 1, max(2 * nev + 1, nev + 20))
    fac = factorize((a - sigma * b).tocsr(), backend)
    t_fac = time.perf_counter() - t0
    solves = [0]

    def counted(x: np.ndarray) -> np.ndarray:
        solves[0] += 1
        return fac.solve(x)

    op = LinearOperator((n, n), matvec=counted, dtype=np.float64)
    v0 = np.random.default_rng(seed).uniform(-1.0, 1.0, n)
    t1 = time.perf_counter()
    with _blas_threads(blas_threads):
        try:
            lam, vec = eigsh(a, nev, b, sigma=sigma, which="LM", OPinv=op, v0=v0, tol=tol, ncv=ncv, maxiter=maxiter)
        except ArpackNoConvergence as err:
            order = np.argsort(err.eigenvalues)
            raise EigenNoConvergence(
                f"ARPACK converged to {len(err.eigenvalues)} of {nev} eigenpairs; try a larger k margin, "
                "a different seed or a finer tolerance",
                eigenvalues=np.asarray(err.eigenvalues)[order],
                eigenvectors=np.asarray(err.eigenvectors)[:, order] if vectors else None,
            ) from err
        t_lan = time.perf_counter() - t1
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        t2 = time.perf_counter()
        recovered = 0
        count = point = None
        if check != "none":
            lam, vec, recovered = _deflation_check(a, b, sigma, counted, lam, vec, k, tol, seed, max_rounds)
        if check == "inertia":
            count, point = _inertia_check(a, b, lam, k)
            if count is not None and count > np.count_nonzero(lam < point):
                lam, vec, more = _deflation_check(
                    a, b, sigma, counted, lam, vec, k, tol, seed + 1, max_rounds, limit=point
                )
                recovered += more
                if count != np.count_nonzero(lam < point):
                    raise EigenNoConvergence(
                        f"inertia says {count} eigenvalues lie below {point:.6g}, the solver found "
                        f"{np.count_nonzero(lam < point)}",
                        eigenvalues=lam[:k],
                    )
        t_chk = time.perf_counter() - t2
    lam, vec = lam[:k], vec[:, :k]
    res = _residuals(a, b, lam, vec)
    info = SolverInfo(
        "shift-invert-lanczos",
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


def _deflation_check(a, b, sigma, solve, lam, vec, k, tol, seed, max_rounds, limit=None):
    """Add eigenpairs missing below ``limit`` (default: the current λ_k) by deflated Lanczos.

    Returns the completed (sorted) eigenvalues and vectors and how many were added.
    """
    n = a.shape[0]
    added = 0
    for rnd in range(max_rounds):
        nchk = min(3, n - vec.shape[1] - 2)
        if nchk < 1:
            return lam, vec, added
        bu = b @ vec  # (n, j)

        def deflated(y: np.ndarray, vec=vec, bu=bu) -> np.ndarray:
            x = solve(y)
            return x - vec @ (bu.T @ x)

        op = LinearOperator((n, n), matvec=deflated, dtype=np.float64)
        v0 = np.random.default_rng(seed + 1000 + rnd).uniform(-1.0, 1.0, n)
        v0 -= vec @ (bu.T @ v0)
        try:
            mu, w = eigsh(
                a, nchk, b, sigma=sigma, which="LM", OPinv=op, v0=v0, tol=tol, ncv=min(n - 1, max(2 * nchk + 1, 20))
            )
        except ArpackNoConvergence as err:
            raise EigenNoConvergence("the completeness check did not converge", eigenvalues=lam[:k]) from err
        bound = lam[min(k, len(lam)) - 1] if limit is None else limit
        new = np.flatnonzero(mu < bound - 1e-9 * abs(bound))
        if len(new) == 0:
            return lam, vec, added
        wn = w[:, new]
        wn -= vec @ (bu.T @ wn)  # B-orthogonal to the found ones up to round-off already; make it exact
        wn /= np.sqrt(np.einsum("ij,ij->j", wn, b @ wn))
        lam = np.concatenate([lam, mu[new]])
        vec = np.concatenate([vec, wn], axis=1)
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
    j = int(np.argmax(gaps > 1e-6)) if np.any(gaps > 1e-6) else None
    if j is None:
        return None, None
    point = 0.5 * (above[j] + above[j + 1])
    count = count_eigenvalues_below(a, b, point)
    if count is None:
        logger.warning("inertia check unavailable for this matrix (SuperLU pivoted); deflation check only")
    return count, point
