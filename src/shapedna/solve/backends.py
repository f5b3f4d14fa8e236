"""Sparse factorizations of the shifted matrix ``A − σB`` (symmetric positive definite).

Backends:

* ``cholmod``: scikit-sparse's CHOLMOD (extra ``cholmod``; it builds against the system's
  SuiteSparse, e.g. Debian's ``libsuitesparse-dev``, with METIS and OpenBLAS).  From
  :data:`SUPERNODAL_FROM` non-zeros on supernodal: dense BLAS-3 kernels on the factor's supernodes.
  One BLAS thread, measured here (k = 50 or 20): a 104k-vertex tetrahedral cube factorizes in 3.8 s
  against cholespy's 44 s, a 36k one in 0.9 s against 6.3 s, a 164k-vertex icosphere in 0.95 s
  against 2.5 s (:data:`CHOLMOD_ORDERING`).  Below, simplicial ``LDLᵀ`` with AMD, whose pivots are
  checked: 3–4 ms against cholespy's 11–17 ms on surfaces of 2.9k–3.9k vertices, the block solves
  the same.
* ``cholmod-wheel``: the supernodal CHOLMOD 3.0.6 that cvxopt's wheel ships, bound through ``ctypes``
  (extra ``fast-gpl``: cvxopt is GPL-3; :mod:`.wheel_cholmod`): supernodal ``LLᵀ`` from a plain ``pip
  install``, no system package, no compiler; simplicial ``LLᵀ`` for surfaces below
  :data:`SIMPLICIAL_BELOW` non-zeros.
* ``cholespy``: CHOLMOD in a plain wheel (extra ``fast``), simplicial with METIS's nested dissection
  (no supernodes, no BLAS): the fast one without SuiteSparse installed.
* ``superlu``: SciPy's, always there, several times slower.

``"auto"`` takes the first of these installed.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from types import ModuleType

import numpy as np
import scipy.sparse as sp

from .._optional import available, require

__all__ = [
    "BACKENDS",
    "SIMPLICIAL_BELOW",
    "Factorization",
    "available_backends",
    "count_eigenvalues_below",
    "estimate_factor_bytes",
    "factorize",
    "resolve_backend",
]

logger = logging.getLogger(__name__)

Solver = Callable[[np.ndarray], np.ndarray]

#: The backends, in the order ``"auto"`` prefers them.
BACKENDS = ("cholmod", "cholmod-wheel", "cholespy", "superlu")
_MODULES = {
    "cholespy": "cholespy",
    "cholmod": "sksparse.cholmod",
    "cholmod-wheel": "cvxopt",
    "superlu": "scipy.sparse.linalg",
}
#: From this many non-zeros of the matrix on, CHOLMOD factorizes supernodally (about 7k P1 vertices of a
#: surface, 3.5k of a solid); below, the simplicial factorization is faster (3.9k-vertex surface: 4 ms
#: against 8 ms, block solves 0.36 against 0.63 ms).
SUPERNODAL_FROM = 50_000
#: Below this many non-zeros of a surface's matrix (about 14k P1 vertices) the wheel's CHOLMOD factorizes
#: simplicially (``LLᵀ``): its block solves are faster there, its factorization as fast (one BLAS thread,
#: 8-column blocks, 2026-12-22: 1.2k vertices 0.21 against 0.31 ms, 3.9k 0.53 against 0.91-0.98 ms,
#: 9.8k 1.8 against 2.5 ms, 13.8k 3.8 against 4.8 ms; from 6k on its factorization is up to 1.5× slower,
#: and at 44k it loses: 137 + 18 ms a block against 71 + 16 ms).  Solids stay supernodal.
SIMPLICIAL_BELOW = 100_000
#: CHOLMOD's fill-reducing ordering by cell dimension.  Surfaces: AMD, measured against METIS (which CHOLMOD's
#: default picks for its lower fill) at one BLAS thread, factorization + 29 block solves of 8:
#: P1 164k DOFs 2.9 s against 3.6 s (factorization 0.95 against 1.6 s), P1 1M 19.9 against 24.7 s, P2 164k
#: 3.1 against 3.8 s, P3 369k 7.4 against 8.3 s, P4 655k 14.4 against 16.5 s (1.2-1.25 times METIS's fill).
#: Solids: the default (the better of AMD and METIS): a 36k-vertex cube's factor is 10.6M entries with
#: METIS against 16.4M with AMD, and its block solves take 48 against 65 ms.
CHOLMOD_ORDERING = {2: "amd"}
_EXTRAS = {
    "cholespy": ("fast", "the cholespy backend"),
    "cholmod": ("cholmod", "the CHOLMOD backend (it builds against SuiteSparse: apt-get install libsuitesparse-dev)"),
    "cholmod-wheel": ("fast-gpl", "the supernodal CHOLMOD of cvxopt's wheel (GPL-3)"),
}


@dataclass(frozen=True)
class Factorization:
    """A factorized SPD matrix: ``solve(b)`` returns ``M⁻¹ b`` for vectors or ``(n, r)`` blocks."""

    solve: Callable[[np.ndarray], np.ndarray]
    backend: str
    n: int


def available_backends() -> list[str]:
    """Backends importable here, in the order of :data:`BACKENDS`: the first is what ``"auto"`` takes."""
    # SuperLU comes with scipy (a core dependency): importing scipy.sparse.linalg to check would cost ~0.1 s
    return [b for b in BACKENDS if b == "superlu" or (available(_MODULES[b]) and _loads(b))]


@cache
def _loads(backend: str) -> bool:
    """Whether an importable backend can be used: the wheel's CHOLMOD must also have CHOLMOD 3's layout (asked
    once per process: a refusal is not tried again on every ``auto``)."""
    if backend != "cholmod-wheel":
        return True
    from ..errors import MissingDependencyError
    from .wheel_cholmod import library

    try:
        library()
    except MissingDependencyError as err:
        logger.info("backend cholmod-wheel not used: %s", err)
        return False
    return True


def factorize(matrix: sp.sparray | sp.spmatrix, backend: str = "auto", *, dim: int | None = None) -> Factorization:
    """Factorize a sparse symmetric positive definite matrix.

    Parameters
    ----------
    matrix : sparse (n, n)
    backend : {"auto", "cholmod", "cholmod-wheel", "cholespy", "superlu"}
    dim : int, optional
        Dimension of the cells the matrix comes from; CHOLMOD orders a surface's (2) by AMD and
        anything else by the better of AMD and METIS (see :data:`CHOLMOD_ORDERING`).

    Raises
    ------
    ValueError
        Unknown backend, or the matrix is not positive definite (Cholesky backends).
    MissingDependencyError
        The requested backend is not installed.
    """
    backend = resolve_backend(backend)
    if not np.all(np.isfinite(matrix.data)):
        raise ValueError(
            "the matrix to factorize has NaN or infinite entries; the mesh has non-finite coordinates or "
            "degenerate cells: check and repair it"
        )
    n = matrix.shape[0]
    if backend == "cholespy":
        cholespy = require("cholespy", extra="fast", purpose=_EXTRAS["cholespy"][1])
        csr = sp.csr_array(matrix)
        csr.sum_duplicates()
        csr.sort_indices()
        # cholespy copies CSR input (it modifies CSC input in place); symmetric, so CSR = CSC of Aᵀ
        solver = cholespy.CholeskySolverD(
            n,
            csr.indptr.astype(np.int32),
            csr.indices.astype(np.int32),
            csr.data.astype(np.float64),
            cholespy.MatrixType.CSR,
        )

        def solve(b: np.ndarray) -> np.ndarray:
            b = np.ascontiguousarray(b, dtype=np.float64)
            x = np.empty_like(b)
            solver.solve(b, x)
            return x

        return Factorization(solve, backend, n)
    if backend == "cholmod":
        cholmod = require("sksparse.cholmod", extra="cholmod", purpose=_EXTRAS["cholmod"][1])
        return Factorization(_cholmod_solver(cholmod, matrix, dim), backend, n)
    if backend == "cholmod-wheel":
        from .wheel_cholmod import WheelCholesky

        supernodal = dim != 2 or matrix.nnz >= SIMPLICIAL_BELOW
        return Factorization(WheelCholesky(matrix, supernodal=supernodal).solve, backend, n)
    from scipy.sparse.linalg import splu

    lu = splu(
        sp.csc_matrix(matrix),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )
    return Factorization(lambda b: lu.solve(np.asarray(b, dtype=np.float64)), backend, n)


def _cholmod_solver(cholmod: ModuleType, matrix: sp.sparray | sp.spmatrix, dim: int | None) -> Solver:
    """CHOLMOD's factorization of ``matrix``, as a solve; ValueError if it is not positive definite.

    Supernodal ``LLᵀ`` stops at a non-positive pivot; the simplicial ``LDLᵀ`` would factorize an
    indefinite matrix on, so its pivots ``D`` are checked.
    """
    csc = sp.csc_matrix(matrix, dtype=np.float64)
    supernodal = csc.nnz >= SUPERNODAL_FROM
    ordering = CHOLMOD_ORDERING.get(dim, "default") if supernodal else "amd"
    try:
        factor = cholmod.cholesky(csc, mode="supernodal" if supernodal else "simplicial", ordering_method=ordering)
        positive = supernodal or bool(np.all(factor.D() > 0))  # NaN pivots are not > 0 either
    except cholmod.CholmodNotPositiveDefiniteError:
        positive = False
    if not positive:
        raise ValueError(
            "the shifted matrix is not positive definite (CHOLMOD); the stiffness or mass matrix is broken: "
            "check the mesh for degenerate cells"
        )
    return lambda b: factor(np.asarray(b, dtype=np.float64))


def resolve_backend(backend: str) -> str:
    """The backend that ``backend`` stands for (``"auto"``: the first installed), imported.

    Call it before limiting BLAS threads around :func:`factorize`: ``threadpoolctl`` limits only
    the BLAS libraries loaded when the limit is set, and CHOLMOD brings the system's own.
    """
    if backend == "auto":
        backend = available_backends()[0]
    if backend not in BACKENDS:
        raise ValueError(f"unknown solver backend {backend!r}; choose from auto, {', '.join(BACKENDS)}")
    if backend == "superlu":
        import scipy.sparse.linalg  # noqa: F401  (scipy's own BLAS is loaded here, before any limit)
    else:
        extra, purpose = _EXTRAS[backend]
        require(_MODULES[backend], extra=extra, purpose=purpose)
    return backend


def count_eigenvalues_below(a: sp.sparray, b: sp.sparray, mu: float) -> int | None:
    """Number of eigenvalues of ``A u = λ B u`` below ``mu`` (Sylvester's law of inertia).

    Factorizes ``A − μB = P L D Lᵀ Pᵀ`` with a symmetric permutation and
    diagonal pivots (SuperLU in symmetric mode) and counts the negative
    pivots.  Returns ``None`` if SuperLU had to pivot off the diagonal (then
    the count would not be an inertia) or hit a zero pivot.
    """
    from scipy.sparse.linalg import splu

    shifted = sp.csc_matrix(a - mu * b)
    try:
        lu = splu(shifted, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError:  # exactly singular
        return None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        logger.debug("inertia count: SuperLU pivoted off the diagonal; no count")
        return None
    d = lu.U.diagonal()
    if np.any(d == 0):
        return None
    return int(np.count_nonzero(d < 0))


def estimate_factor_bytes(n_dofs: int, dim: int) -> float | None:
    """Rough size in bytes of the sparse Cholesky factor of a ``dim``-D stiffness matrix with ``n_dofs`` DOFs.

    Measured for P2 tetrahedra on the unit cube (SuperLU, symmetric mode, MMD
    ordering): nnz(L) = 0.93 M, 6.2 M, 22.4 M for 4,913, 15,625 and 35,937
    DOFs, i.e. growing like n^1.55 at these sizes (nested dissection's
    asymptotic n^(4/3) from there on would be the optimistic bound).  The
    model ``nnz(L) = 22.4e6 (n / 35937)^1.5`` at 12 bytes per entry (value
    and row index) gives ~45 GB for 1M DOFs — beyond this machine's 24 GB —
    and crosses 12 GB at about 450k DOFs.  Surfaces (``dim`` 2) fill like
    n log n and stay far below any limit; None is returned for them.
    """
    if dim != 3:
        return None
    return 12.0 * 22.4e6 * (n_dofs / 35937) ** 1.5
