"""Block shift-invert Lanczos with full re-orthogonalization and thick restart.

Works on ``OP = (A − σB)⁻¹ B``, which is self-adjoint in the B-inner product
and whose largest eigenvalues ``ν = 1/(λ − σ)`` belong to the smallest λ.
Compared with ARPACK's single-vector Lanczos it

* applies the factorization to blocks of vectors (a block triangular solve
  costs far less per vector than single solves),
* orthogonalizes with matrix–matrix products (BLAS 3) instead of
  matrix–vector products,
* captures every eigenvalue of multiplicity up to the block size from a
  random start block, and
* supports deflation by known eigenvectors, which the completeness check uses.

The projected matrix ``T = VᵀB·OP·V`` is built from the explicit
orthogonalization coefficients; Ritz residuals come from the coupling block
of the Krylov relation ``OP V = V T + W R Eᵀ``.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["BasisMemory", "BlockLanczosResult", "basis_capacity", "block_lanczos"]

logger = logging.getLogger(__name__)

#: Size, relative to ``‖w‖_B``, below which a re-orthogonalization pass's coefficients are not applied
#: (1e-12 against Euclidean norms before: the same level in B-norm for a unit shape of ~10⁴ vertices,
#: but a different one for every size of shape).
SKIP_LEVEL = 1e-10


@dataclass(frozen=True)
class BlockLanczosResult:
    """Largest eigenpairs ``nu`` (descending), vectors ``x`` (B-orthonormal), counters."""

    nu: np.ndarray
    x: np.ndarray
    residuals: np.ndarray
    converged: bool
    n_solves: int
    n_restarts: int


#: Bases of at least this many bytes get their pages touched by a helper thread (see :class:`BasisMemory`).
PREFAULT_FROM = 64e6


class BasisMemory:
    """The basis ``V`` and ``BV``, ``(n, cap)`` column-major, with their pages touched ahead of use.

    The first write to fresh memory costs a page fault per page: for the 2 × 164k × 250 doubles of a
    k = 50 basis about 0.9 s of the iteration, on one core.  Created before the factorization, a
    helper thread writes the arrays once on the other core while the factorization runs (numpy's fill
    releases the GIL); :meth:`arrays` waits for it.  The values written are never read.
    """

    def __init__(self, n: int, cap: int, *, prefault: bool = True) -> None:
        self.v = np.empty((n, cap), order="F")
        self.bv = np.empty((n, cap), order="F")
        self._thread: threading.Thread | None = None
        if prefault and 16.0 * n * cap >= PREFAULT_FROM:
            self._thread = threading.Thread(target=self._touch, name="shapedna-prefault", daemon=True)
            self._thread.start()

    def _touch(self) -> None:
        self.v.fill(0.0)
        self.bv.fill(0.0)

    @property
    def prefaulting(self) -> bool:
        """Whether a thread is touching the basis's pages ahead of the first use (large bases)."""
        return self._thread is not None

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``V, BV``, once their pages are in."""
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        return self.v, self.bv


def basis_capacity(n: int, nev: int, *, block: int, basis: int, buffer: int = 0, n_deflated: int = 0) -> int:
    """Columns of the basis :func:`block_lanczos` allocates for these arguments."""
    cap = max(basis, nev + buffer + block + 2 * block)
    return min(cap, n - n_deflated)


def _cholqr(
    w: np.ndarray, bw: np.ndarray, out: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """One B-Cholesky-QR step ``W = Q R``; ``None`` if the Gram matrix is numerically singular.

    ``out``: two ``(n, r)`` arrays that receive ``Q`` and ``BQ`` (no fresh
    memory: on large problems first-touch page faults cost more than the product).
    """
    g = w.T @ bw
    try:
        r = np.linalg.cholesky(0.5 * (g + g.T)).T
    except np.linalg.LinAlgError:
        return None
    d = np.abs(np.diag(r))
    if d.min() <= 1e-7 * d.max():
        return None
    rinv = np.linalg.inv(r)  # a small (block × block) triangular matrix
    if out is None:
        return w @ rinv, bw @ rinv, r
    return np.matmul(w, rinv, out=out[0]), np.matmul(bw, rinv, out=out[1]), r


def _b_orthonormalize(
    w: np.ndarray,
    b: sp.sparray,
    rng: np.random.Generator,
    work: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``W = Q R`` with ``QᵀBQ = I`` (Cholesky QR twice, for orthogonality to working precision).

    Rank-deficient directions are replaced by random ones whose rows of R are
    zero.  Returns ``Q, BQ, R``; with ``work`` (four ``(n, r)`` arrays, column-major) ``Q`` and
    ``BQ`` are written into its last two.
    """
    bw = b @ w
    first = _cholqr(w, bw, None if work is None else work[:2])
    if first is not None:
        q, bq, r = first
        second = _cholqr(q, bq, None if work is None else work[2:])
        if second is not None:
            q, bq, r2 = second
            return q, bq, r2 @ r
    g = w.T @ bw
    d, z = np.linalg.eigh(0.5 * (g + g.T))
    keep = d > 1e-14 * max(d.max(), 1e-300)
    s = np.sqrt(d[keep])
    r = np.zeros_like(g)
    r[: keep.sum()] = (z[:, keep] * s).T
    n_new = w.shape[1] - int(keep.sum())
    q = np.concatenate([(w @ z[:, keep]) / s, rng.uniform(-1, 1, (w.shape[0], n_new))], axis=1)
    bq = b @ q
    for _ in range(2):
        step = _cholqr(q, bq)
        if step is None:  # pragma: no cover - a random block is never singular in practice
            raise np.linalg.LinAlgError("cannot B-orthonormalize the Lanczos block")
        q, bq, rr = step
        r = rr @ r
    return q, bq, r


#: Decades by which the worst wanted residual falls per block step near convergence: most often, and at
#: most (56 meshes of 0.7k–10k vertices, k = 50, a Rayleigh–Ritz step recorded at every block).
TYPICAL_DECADES, FASTEST_DECADES = 0.75, 0.96


def _steps_to_next_ritz(res: np.ndarray, nu: np.ndarray, tol: float, j: int, n: int, bs: int) -> int:
    """Block steps until the next Rayleigh–Ritz step, from the decades the worst wanted residual has to go.

    Where the eigh of the projected matrix (~9 j³ flops) costs more than a block step (~``n · bs ·
    (60 + 4 j)``: small problems), the next step is where :data:`TYPICAL_DECADES` a step would converge,
    but no later than one step after where :data:`FASTEST_DECADES` would; where it costs less, where even
    a decade a step would not yet have.  So while the residuals fall by at most 0.96 decades a step the
    iteration stops at most one block late (never, where the eigh is cheap); the schedule changes the
    work, not the convergence test.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        worst = float(np.max(res / (tol * np.abs(nu)), initial=0.0))
        decades = np.log10(worst) if worst > 0 else 0.0
    if not np.isfinite(decades) or decades <= 0:
        return 1
    if 9 * j**3 > n * bs * (60 + 4 * j):
        steps = min(np.ceil(decades / TYPICAL_DECADES), np.ceil(decades / FASTEST_DECADES) + 1)
    else:
        steps = max(1.0, np.floor(decades))
    return int(min(steps, 64))


def _first_ritz(nev: int, n: int, bs: int) -> int:
    """Basis size of the first Rayleigh–Ritz step: ``nev``, or ``3 nev`` where the eigh at that size
    costs more than a block step (below ~7k DOFs for nev = 56: converging nev pairs takes ~4 nev vectors,
    so earlier steps cannot stop the iteration and would only cost their eigh)."""
    j = 3 * nev
    return j if 9 * j**3 > n * bs * (60 + 4 * j) else nev


def block_lanczos(
    solve: Callable[[np.ndarray], np.ndarray],
    b: sp.sparray,
    nev: int,
    *,
    block: int,
    basis: int,
    tol: float,
    seed: int,
    buffer: int = 0,
    deflate: tuple[np.ndarray, np.ndarray] | None = None,
    max_restarts: int = 200,
    value_tol: float | None = None,
    memory: BasisMemory | None = None,
) -> BlockLanczosResult:
    """The ``nev`` largest eigenpairs of ``OP = solve(B ·)`` in the B-inner product.

    Parameters
    ----------
    solve : callable
        ``(A − σB)⁻¹`` applied to an ``(n, r)`` block.
    b : sparse (n, n)
        The mass matrix.
    nev : int
        Number of eigenpairs that must converge.
    block : int
        Block size.
    basis : int
        Largest basis before a thick restart (rounded up to whole blocks).
    tol : float
        Converged when ``‖OP x − ν x‖_B ≤ tol · ν``.
    seed : int
        Seed of the random start block.
    buffer : int
        Extra Ritz vectors kept at restarts beyond ``nev`` (not required to
        converge); they speed up convergence at a cluster boundary.
    deflate : (U, BU), optional
        B-orthonormal vectors (and B times them) to keep out of the basis.
    max_restarts : int
        Give up (``converged=False``) after this many restarts.
    value_tol : float, optional
        Also stop when the ``nev`` largest Ritz *values* change by less than
        this (relative) from one block step to the next: enough to locate
        the top of the spectrum when the vectors need not converge (the
        vectors returned then carry their residuals).
    memory : BasisMemory, optional
        Preallocated basis arrays of at least :func:`basis_capacity` columns (fresh ones otherwise).
    """
    n = b.shape[0]
    rng = np.random.default_rng(seed)
    bs = block
    keep_n = nev + buffer + bs
    cap = basis_capacity(
        n, nev, block=bs, basis=basis, buffer=buffer, n_deflated=0 if deflate is None else len(deflate[0].T)
    )
    # column-major, so that the leading columns V[:, :j] are one contiguous BLAS operand
    if memory is None or memory.v.shape[0] != n or memory.v.shape[1] < cap:
        memory = BasisMemory(n, cap, prefault=False)  # nothing to overlap with: pages come in as used
    v, bv = memory.arrays()
    t = np.zeros((cap, cap))

    def project(w: np.ndarray) -> np.ndarray:
        if deflate is not None:
            u, bu = deflate
            w = w - u @ (bu.T @ w)
        return w

    # work arrays, allocated once: fresh memory for every block product would cost page faults
    work = tuple(np.empty((n, bs), order="F") for _ in range(4))
    tmp = np.empty((n, bs), order="F")  # re-made in the order of the solves' output (CHOLMOD's F, cholespy's C)
    q, bq, _ = _b_orthonormalize(project(rng.uniform(-1.0, 1.0, (n, bs))), b, rng)
    v[:, :bs], bv[:, :bs] = q, bq
    j, cur = bs, slice(0, bs)
    n_solves = restarts = 0
    previous = None
    # ‖w‖_B² ≈ b_size ‖w‖²: the skip test compares B-inner products with it, whatever the shape's size
    b_size = float(np.abs(b.diagonal()).mean())
    next_ritz = _first_ritz(nev, n, bs)  # basis size of the next Rayleigh–Ritz step
    while True:
        w = project(solve(bv[:, cur]))
        if w.flags.f_contiguous != tmp.flags.f_contiguous:
            tmp = np.empty_like(w)
        n_solves += bs
        w, c = _orthogonalize(w, v, bv, j, bs, tmp, b_size)
        t[:j, cur] = c
        t[cur, :j] = t[:j, cur].T
        q, bq, r = _b_orthonormalize(w, b, rng, work)
        if deflate is not None:  # keep the new block out of span(U) to working precision
            q = project(q)
            bq = b @ q
        extend = True  # the new block continues the recurrence (False after a restart)
        # no Ritz values before the basis can hold nev vectors (unless a restart or value_tol needs them),
        # then again when the worst residual may have reached the tolerance (a deterministic schedule)
        if j >= next_ritz or value_tol is not None or j + bs > cap:
            theta, s, top, want = _rayleigh_ritz(t, j, nev)
            res = np.linalg.norm(r @ s[cur, :][:, want], axis=0)
            nu = theta[want]
            done = j >= nev and np.all(res <= tol * np.abs(nu))
            steps = _steps_to_next_ritz(res, nu, tol, j, n, bs)
            next_ritz = j + bs * steps
            if value_tol is not None and previous is not None and len(previous) == len(nu) and j >= 3 * bs:
                done = done or bool(np.all(np.abs(nu - previous) <= value_tol * np.abs(nu)))
            previous = nu
            if done:
                x = v[:, :j] @ s[:, want]
                return BlockLanczosResult(nu, x, res / np.abs(nu), True, n_solves, restarts)
            if j + bs > cap:
                if restarts >= max_restarts:
                    x = v[:, :j] @ s[:, want]
                    return BlockLanczosResult(nu, x, res / np.abs(nu), False, n_solves, restarts)
                restarts += 1
                extend = False
                j = _thick_restart(v, bv, t, theta, s, top[: min(keep_n, j - bs)], r, cur, j, bs)
                next_ritz = j + bs * steps  # counted from the restarted basis
        if extend:
            t[j : j + bs, cur] = r
            t[cur, j : j + bs] = r.T
        v[:, j : j + bs], bv[:, j : j + bs] = q, bq
        cur = slice(j, j + bs)
        j += bs


def _orthogonalize(
    w: np.ndarray, v: np.ndarray, bv: np.ndarray, j: int, bs: int, tmp: np.ndarray, b_size: float
) -> tuple[np.ndarray, np.ndarray]:
    """``w`` B-orthogonalized against the basis ``V[:, :j]``, and the coefficients ``(j, bs)`` removed.

    First the last two blocks, which carry the three-term recurrence (most of ``w``), then one
    full classical Gram–Schmidt pass, repeated only if it removed more than half of what was left
    ("twice is enough").  A pass whose coefficients are all below :data:`SKIP_LEVEL` (relative) is
    not applied: it would change ``w`` by less than that, and the basis stays orthogonal to
    ~SKIP_LEVEL (measured: the level grows ~100× per step when not restored, so about every other
    step still applies its pass).  ``tmp`` is the output buffer of the block products.
    """
    loc = slice(max(0, j - 2 * bs), j)
    c = np.zeros((j, bs))
    c[loc] = bv[:, loc].T @ w
    w -= np.matmul(v[:, loc], c[loc], out=tmp if w.shape == tmp.shape else None)
    norm0 = np.einsum("ij,ij->j", w, w)  # Euclidean norms suffice for the heuristics, scaled by B's size
    for _ in range(2):
        ci = bv[:, :j].T @ w
        if np.abs(ci).max() <= SKIP_LEVEL * np.sqrt(b_size * norm0.max()):  # B-inner products vs ‖w‖_B
            break
        w -= np.matmul(v[:, :j], ci, out=tmp if w.shape == tmp.shape else None)
        c += ci
        norm1 = np.einsum("ij,ij->j", w, w)
        if np.all(norm1 >= 0.25 * norm0):
            break
        norm0 = norm1
    return w, c


def _rayleigh_ritz(t: np.ndarray, j: int, nev: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Ritz values and vectors of the projected matrix ``T[:j, :j]``: ``(θ, S, order largest first, the wanted)``."""
    tj = 0.5 * (t[:j, :j] + t[:j, :j].T)
    theta, s = np.linalg.eigh(tj)
    top = np.argsort(theta)[::-1]
    return theta, s, top, top[: min(nev, j)]


def _thick_restart(
    v: np.ndarray,
    bv: np.ndarray,
    t: np.ndarray,
    theta: np.ndarray,
    s: np.ndarray,
    kept: np.ndarray,
    r: np.ndarray,
    cur: slice,
    j: int,
    bs: int,
) -> int:
    """Keep the Ritz vectors ``kept`` as the new basis (in place), with ``T`` diagonal and coupled to the next block.

    ``R`` (the new block's coefficients) times the last block rows ``S[cur, :]`` couples the next
    block to the kept Ritz vectors.  Returns the new basis size.
    """
    kn = len(kept)
    sk = s[:, kept]
    v[:, :kn] = v[:, :j] @ sk
    bv[:, :kn] = bv[:, :j] @ sk
    t[:] = 0.0
    t[:kn, :kn] = np.diag(theta[kept])
    coupling = r @ s[cur, :][:, kept]  # (bs, kn)
    t[kn : kn + bs, :kn] = coupling
    t[:kn, kn : kn + bs] = coupling.T
    return kn
