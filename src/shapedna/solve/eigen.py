"""The lowest eigenpairs of the generalized problem ``A u = λ B u``: the dispatcher and the shift-invert path.

:func:`smallest_eigenpairs` chooses how to solve:

* small problems (at most :data:`DENSE_LIMIT` DOFs, or a quarter of the
  spectrum and at most :data:`DENSE_FALLBACK_LIMIT` DOFs): all eigenpairs of
  the shift-inverted pencil by LAPACK (:mod:`shapedna.solve.dense`);
* otherwise, by default, shift-invert Lanczos with a single sparse
  factorization of ``A − σB`` (:mod:`shapedna.solve.backends`), σ < 0 so that
  the shifted matrix is definite: shapedna's block Lanczos
  (:mod:`shapedna.solve.lanczos`, default) or ARPACK through SciPy, each
  followed by a completeness check (:mod:`shapedna.solve.completeness`).
  This path is run here;
* LOBPCG with an algebraic multigrid preconditioner and no factorization
  (:mod:`shapedna.solve.lobpcg`) when asked for, or when the factor would not
  fit in :data:`FACTOR_MEMORY_LIMIT` bytes.

The dense and the shift-invert results are verified explicitly before they
are returned (:func:`shapedna.solve.pairs.verify_pairs`: residuals of the
shift-inverted problem, B-orthonormality); a result that fails raises
:class:`~shapedna.solve.convergence.EigenNoConvergence`.
"""

from __future__ import annotations

import contextlib
import logging
import numbers
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .._options import UNSET, grouped
from ..progress import report
from .arpack import arpack_eigenpairs
from .backends import BACKENDS, factorize, resolve_backend
from .completeness import complete, resolve_check
from .convergence import EigenNoConvergence, converged_prefix
from .dense import dense_eigenpairs
from .lanczos import BasisMemory, basis_capacity, block_lanczos
from .lobpcg import lobpcg_eigenpairs
from .pairs import fix_signs, verify_pairs
from .spectrum import EigenResult, SolverInfo

__all__ = [
    "BASIS_MEMORY",
    "CHECKS",
    "DENSE_FALLBACK_LIMIT",
    "DENSE_LIMIT",
    "FACTOR_MEMORY_LIMIT",
    "METHODS",
    "SAFE_BLOCK",
    "EigenOptions",
    "block_params",
    "check_solver_options",
    "default_shift",
    "smallest_eigenpairs",
]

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
METHODS = ("auto", "block", "arpack", "lobpcg")
#: ``method="auto"`` switches from the factorization (block Lanczos) to LOBPCG with an algebraic
#: multigrid preconditioner (extra ``amg``) when the estimated Cholesky factor would not fit in
#: this many bytes (the machines here have 24 GB; half of it is left for everything else).
FACTOR_MEMORY_LIMIT = 12e9
#: Bytes the Lanczos basis (``V`` and ``BV``) may take when it is enlarged beyond ``3 nev`` vectors.
BASIS_MEMORY = 3e9

Solve = Callable[[np.ndarray], np.ndarray]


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


@dataclass(frozen=True)
class EigenOptions:
    """How :func:`smallest_eigenpairs` solves (each field is also one of its keywords; see there).

    Attributes
    ----------
    method, sigma, backend, check, tol, margin, block, seed, blas_threads, max_rounds, maxiter
        As the keywords of :func:`smallest_eigenpairs`.  Which ones a path uses: the dense path
        ``tol`` and ``backend``; LOBPCG ``tol``, ``seed`` and ``maxiter``; shift-invert all.
    """

    method: str = "auto"
    sigma: float | None = None
    backend: str = "auto"
    check: str = "auto"
    tol: float = 1e-6
    margin: int | None = None
    block: int | None = None
    seed: int = 0
    blas_threads: int | None = 1
    max_rounds: int = 10
    maxiter: int | None = None


def smallest_eigenpairs(
    a: sp.sparray,
    b: sp.sparray,
    k: int,
    options: EigenOptions | None = None,
    *,
    vectors: bool = False,
    factor_bytes: float | None = None,
    dim: int | None = None,
    method: str = UNSET,
    sigma: float | None = UNSET,
    backend: str = UNSET,
    check: str = UNSET,
    tol: float = UNSET,
    margin: int | None = UNSET,
    block: int | None = UNSET,
    seed: int = UNSET,
    blas_threads: int | None = UNSET,
    max_rounds: int = UNSET,
    maxiter: int | None = UNSET,
) -> EigenResult:
    """The ``k`` smallest eigenpairs of ``A u = λ B u`` (A symmetric PSD, B SPD).

    Small problems are solved densely whatever the options but ``tol`` and
    ``backend`` (see the module docstring); ``method="lobpcg"`` uses only ``tol``, ``seed``, ``vectors``
    and ``maxiter`` (its shift is always :func:`default_shift`, it runs no check).

    Parameters
    ----------
    a, b : sparse (n, n)
    k : int
        Number of eigenpairs, ``1 ≤ k ≤ n``; at most ``n // 3`` for shift-invert Lanczos.
    options : EigenOptions, optional
        The solver's options in one object; or give them as the keywords below (not both:
        ``TypeError``).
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
        Completeness check, see :mod:`shapedna.solve.completeness`.
    vectors : bool
        Return eigenvectors, B-orthonormal (``UᵀBU = I``) with a deterministic sign.
    tol : float
        Relative residual of the shift-inverted eigenpairs,
        ``‖OP x − ν x‖_B ≤ tol · ν``; the result is verified at ten times it
        (:func:`shapedna.solve.pairs.verify_pairs`).  Eigenvalue errors are of the order of
        the squared residual over the gap, far below ``tol`` (measured with
        the default 1e-6 against a tol = 1e-14 ARPACK run, k = 50: at most
        2e-12 relative on icospheres of 10k and 41k vertices and the bunny).
    margin : int, optional
        Eigenpairs computed beyond k.  Default 0 for the block method (its
        restarts keep a block of extra Ritz vectors anyway) and
        ``max(4, k // 10)`` for ARPACK (so that the top cluster is resolved)
        and for the inertia check (which needs a gap above λ_k).
    block : int, optional
        Block size of the block method; default ``min(8, max(SAFE_BLOCK, nev // 4))``
        with ``nev = min(k + margin, n // 3)``, i.e. 6 to 8.
    seed : int
        Seed of the start vector/block; same input and seed give the same output.
    blas_threads : int or None
        BLAS threads during the dense solve and the iteration (1 is fastest on
        small, busy machines: a 289-DOF dense solve took 1.8 s with two threads
        beside another busy process, 15 ms with one; ``None`` leaves the setting
        alone).
    max_rounds : int
        Deflation rounds before giving up.
    maxiter : int, optional
        Restart limit (block: thick restarts, default 200; ARPACK: SciPy's default; LOBPCG: 500 iterations).
    factor_bytes : float, optional
        The caller's estimate of the Cholesky factor's size (see
        :func:`shapedna.solve.backends.estimate_factor_bytes`), for ``method="auto"``.
    dim : int, optional
        Dimension of the cells (2 surfaces, 3 solids): chooses the factorization's ordering
        (:func:`shapedna.solve.backends.factorize`).

    Raises
    ------
    ValueError
        Bad k, method, check or backend.
    EigenNoConvergence
        The iteration did not converge, the check could not complete the
        spectrum, or the result failed verification; carries the lowest eigenpairs that converged in a row.
    """
    flat = {"method": method, "sigma": sigma, "backend": backend, "check": check, "tol": tol, "margin": margin}
    flat.update(block=block, seed=seed, blas_threads=blas_threads, max_rounds=max_rounds, maxiter=maxiter)
    opts = grouped(EigenOptions, options, flat, name="options")
    n = a.shape[0]
    _validate(k, n, opts.method, opts.check, opts.backend)
    t0 = time.perf_counter()
    if n <= DENSE_LIMIT or (k >= n // 4 and n <= DENSE_FALLBACK_LIMIT):
        import scipy.linalg  # noqa: F401  (its BLAS loaded before the limit, which covers loaded libraries)

        report("eigensolve")
        with _blas_threads(opts.blas_threads):
            return dense_eigenpairs(a, b, k, vectors=vectors, tol=opts.tol, backend=opts.backend, t0=t0)
    resolved = _resolve_method(opts.method, factor_bytes)
    if resolved == "lobpcg":
        report("eigensolve")
        return lobpcg_eigenpairs(
            a, b, k, sigma=default_shift(a, b), tol=opts.tol, seed=opts.seed, vectors=vectors,
            maxiter=opts.maxiter or 500, t0=t0,
        )  # fmt: skip
    return _shift_invert(a, b, k, opts, method=resolved, vectors=vectors, t0=t0, dim=dim)


def check_solver_options(*, method: str, check: str, backend: str) -> None:
    """Raise ValueError for an unknown method, check or backend (``compute_spectrum`` calls it before any work)."""
    for name, value, allowed in (
        ("method", method, METHODS),
        ("check", check, CHECKS),
        ("backend", backend, ("auto", *BACKENDS)),
    ):
        if not isinstance(value, str) or value not in allowed:
            raise ValueError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")


def _validate(k: int, n: int, method: str, check: str, backend: str) -> None:
    """Raise ValueError for an unknown check, method or backend or an impossible k (TypeError: k not an integer)."""
    check_solver_options(method=method, check=check, backend=backend)
    if not isinstance(k, numbers.Integral) or isinstance(k, bool):
        raise TypeError(f"the number of eigenvalues k must be an integer, got {k!r}")
    if not 1 <= k <= n:
        raise ValueError(
            f"cannot compute {k} eigenvalues of a problem with {n} degrees of freedom; "
            f"ask for at most {n} (or refine the mesh / raise the degree)"
        )


def _resolve_method(method: str, factor_bytes: float | None) -> str:
    """``"auto"`` → ``"lobpcg"`` if the factor would exceed :data:`FACTOR_MEMORY_LIMIT`, else ``"block"``."""
    if method != "auto":
        return method
    if factor_bytes is not None and factor_bytes > FACTOR_MEMORY_LIMIT:
        logger.info("factor would need ~%.1f GB: LOBPCG with AMG instead of a factorization", factor_bytes / 1e9)
        return "lobpcg"
    return "block"


def _shift_invert(
    a: sp.sparray,
    b: sp.sparray,
    k: int,
    opts: EigenOptions,
    *,
    method: str,
    vectors: bool,
    t0: float,
    dim: int | None = None,
) -> EigenResult:
    """Factorize ``A − σB``, run block Lanczos or ARPACK, then the completeness check (``method`` resolved)."""
    sigma, backend, check, tol, margin = opts.sigma, opts.backend, opts.check, opts.tol, opts.margin
    block, seed, blas_threads, max_rounds, maxiter = (
        opts.block,
        opts.seed,
        opts.blas_threads,
        opts.max_rounds,
        opts.maxiter,
    )
    n = a.shape[0]
    if k > n // 3:
        raise ValueError(
            f"{k} eigenvalues is more than a third of the {n} degrees of freedom; shift-invert Lanczos is "
            f"meant for the low end of the spectrum: ask for at most {n // 3} or refine the mesh"
        )
    sigma = default_shift(a, b) if sigma is None else float(sigma)
    if margin is None:  # the inertia count needs computed eigenvalues above λ_k to find a gap
        margin = 0 if method == "block" and check != "inertia" else max(4, k // 10)
    nev = min(k + margin, n // 3)
    block_size, basis = block_params(nev, n, block)
    solves = [0]
    memory = None
    if method == "block":  # its pages go in on the other core while the factorization runs
        memory = BasisMemory(n, basis_capacity(n, nev, block=block_size, basis=basis, buffer=nev - k))
    shifted = (a - sigma * b).tocsr()
    backend = resolve_backend(backend)  # imported before the BLAS limit, which covers loaded libraries
    if method == "arpack":
        import scipy.sparse.linalg  # noqa: F401  (the same: scipy's BLAS)
    with _blas_threads(blas_threads):  # the factorization's BLAS too: the same digits whatever the thread count
        report("factorizing")
        fac = factorize(shifted, backend, dim=dim)
        t_fac = time.perf_counter() - t0
        report("eigensolve")

        def counted(x: np.ndarray) -> np.ndarray:
            solves[0] += 1 if x.ndim == 1 else x.shape[1]
            return fac.solve(x)

        t1 = time.perf_counter()
        if method == "block":
            lam, vec = _run_block(counted, b, sigma, nev, k, tol, seed, (block_size, basis), maxiter, memory)
            memory = None  # the basis (2 · 8 n · basis bytes) is not needed by the check: free it first
        else:
            lam, vec = arpack_eigenpairs(
                counted, a, b, sigma, nev, tol=tol, seed=seed, maxiter=maxiter, vectors=vectors
            )
        t_lan = time.perf_counter() - t1
        t2 = time.perf_counter()
        check = resolve_check(check, method, lam, k, block_size)
        done = complete(check, a, b, sigma, counted, lam, vec, k, tol=tol, seed=seed, max_rounds=max_rounds)
        lam, vec = done.eigenvalues[:k], done.eigenvectors[:, :k]
        res = verify_pairs(a, b, fac.solve, lam, vec, tol=tol, method={"block": "block Lanczos"}.get(method, "ARPACK"))
        t_chk = time.perf_counter() - t2
    info = SolverInfo(
        "block-lanczos" if method == "block" else "arpack",
        fac.backend,
        sigma,
        k,
        nev,
        check,
        n_recovered=done.n_recovered,
        inertia_count=done.inertia_count,
        inertia_point=done.inertia_point,
        n_solves=solves[0],
        max_residual=float(res.max()),
        timings={"factorize": t_fac, "lanczos": t_lan, "check": t_chk},
    )
    if done.n_recovered:
        logger.warning("completeness check recovered %d eigenvalue(s) that Lanczos had missed", done.n_recovered)
    return EigenResult(lam, fix_signs(vec) if vectors else None, info)


@contextlib.contextmanager
def _blas_threads(n: int | None) -> Iterator[None]:
    """Limit BLAS threads (threadpoolctl, a core dependency) for the dense and the iterative work."""
    if n is None:
        yield
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=n, user_api="blas"):
        yield


def block_params(nev: int, n: int, block: int | None) -> tuple[int, int]:
    """Block size and basis size of the block method for ``nev`` eigenpairs of an n-DOF problem.

    The basis holds up to ``5 nev`` vectors (at most ``3 nev + 100``, and its ``V, BV`` at most
    :data:`BASIS_MEMORY` bytes, never fewer than ``3 nev``): converging nev pairs takes about 4.5 nev
    block vectors (k = 50: 216–232 on icospheres and the bunny), so a basis that holds them needs no
    thick restart, whose basis rotation costs more than the extra vectors (164k DOFs, k = 50: 224
    solves and no restart instead of 240 and two, 13 % less CPU time).
    """
    bs = block or min(8, max(SAFE_BLOCK, nev // 4))
    floor = max(3 * nev, nev + 6 * bs)
    wanted = min(5 * nev, 3 * nev + 100, int(BASIS_MEMORY // (16 * max(n, 1))))
    basis = min(max(floor, wanted), n // 2)
    return bs, basis


def _run_block(
    solve: Solve,
    b: sp.sparray,
    sigma: float,
    nev: int,
    k: int,
    tol: float,
    seed: int,
    sizes: tuple[int, int],
    maxiter: int | None,
    memory: BasisMemory | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``nev`` eigenpairs by block shift-invert Lanczos, ascending; raises EigenNoConvergence with the converged.

    ``sizes``: the block and basis sizes (:func:`block_params`).
    """
    bs, basis = sizes
    res = block_lanczos(
        solve,
        b,
        nev,
        block=bs,
        basis=basis,
        tol=tol,
        seed=seed,
        buffer=nev - k,
        max_restarts=maxiter or 200,
        memory=memory,
    )
    lam = sigma + 1.0 / res.nu
    order = np.argsort(lam)
    lam, vec = lam[order], res.x[:, order]
    if not res.converged:
        good = res.residuals[order] <= tol
        m = converged_prefix(good)
        raise EigenNoConvergence(
            f"block Lanczos converged to {int(good.sum())} of {nev} eigenpairs after {res.n_restarts} restarts "
            f"(the lowest {m} in a row); try a larger margin, block or tolerance",
            eigenvalues=lam[:m],
            eigenvectors=vec[:, :m],
        )
    return lam, vec
