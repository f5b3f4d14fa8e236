"""Completeness checks: no eigenvalue below the k-th may be missing from a Lanczos result.

Lanczos may silently miss copies of a multiple eigenvalue (the sphere's
``l(l+1)`` has multiplicity ``2l+1``): in exact arithmetic a Krylov space holds
only one vector of each eigenspace.  shapedna therefore *checks* every
shift-invert result (``check=`` of :func:`shapedna.solve.smallest_eigenpairs`):

``check="deflation"``
    A second, small block Lanczos run on the operator deflated by the
    eigenvectors found (``(I − U Uᵀ B)(A − σB)⁻¹B``), whose dominant
    eigenvalue is the lowest eigenvalue *not* found.  If it lies below the
    k-th, it is added and the check repeats (:func:`deflation_check`).  Costs
    a few dozen extra solves with the same factor.
``check="inertia"``
    Additionally counts the eigenvalues below a point in the gap above the
    k-th by Sylvester's law of inertia (an LDLᵀ factorization of the
    indefinite ``A − μB``, :func:`inertia_check`): a proof of completeness, at
    the price of a second, unsymmetric-code factorization.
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
    runs.  For ARPACK: always the deflation check (:func:`resolve_check`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from .backends import count_eigenvalues_below
from .convergence import EigenNoConvergence
from .lanczos import block_lanczos

__all__ = [
    "CLUSTER_GAP",
    "LOOSE_VALUE_TOL",
    "PROBE_RESTARTS",
    "Completion",
    "complete",
    "deflation_check",
    "inertia_check",
    "largest_cluster",
    "resolve_check",
]

logger = logging.getLogger(__name__)

#: Eigenvalues closer than this (relative) count as one cluster for the completeness decision.  It is
#: the residual tolerance of the iteration: eigenvalues further apart are told apart by the residual
#: test itself (measured on the 164k-vertex icosphere: sub-clusters 3e-6 apart were all complete).
CLUSTER_GAP = 1e-6
#: The deflation check first locates the top of the deflated spectrum to this relative accuracy.
LOOSE_VALUE_TOL = 1e-6
#: Restarts allowed to a probe of the deflation check (a tight probe inside a cluster may never settle).
PROBE_RESTARTS = 40

Solve = Callable[[np.ndarray], np.ndarray]


class Completion(NamedTuple):
    """A spectrum after the completeness check (see :func:`complete`)."""

    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    n_recovered: int
    inertia_count: int | None
    inertia_point: float | None


def largest_cluster(lam: np.ndarray) -> int:
    """Size of the largest group of (sorted) eigenvalues with relative gaps below :data:`CLUSTER_GAP`."""
    if len(lam) < 2:
        return len(lam)
    scale = np.maximum(np.abs(lam[1:]), 1e-12 * np.abs(lam).max())
    breaks = np.flatnonzero(np.diff(lam) > CLUSTER_GAP * scale)
    sizes = np.diff(np.concatenate([[-1], breaks, [len(lam) - 1]]))
    return int(sizes.max())


def resolve_check(check: str, method: str, lam: np.ndarray, k: int, block_size: int) -> str:
    """The check to run: ``check`` itself unless it is ``"auto"`` (see the module docstring).

    Parameters
    ----------
    check : {"auto", "deflation", "inertia", "none"}
    method : {"block", "arpack"}
    lam : array
        Eigenvalues computed by the main run, ascending.
    k : int
        Eigenvalues requested.
    block_size : int
        Block size of the block method.
    """
    if check != "auto":
        return check
    return "deflation" if method == "arpack" or largest_cluster(lam[:k]) >= block_size else "none"


def complete(
    check: str,
    a: sp.sparray,
    b: sp.sparray,
    sigma: float,
    solve: Solve,
    lam: np.ndarray,
    vec: np.ndarray,
    k: int,
    *,
    tol: float,
    seed: int,
    max_rounds: int,
) -> Completion:
    """Run the completeness check ``check`` (not ``"auto"``) on a shift-invert result.

    Parameters
    ----------
    check : {"deflation", "inertia", "none"}
    a, b : sparse (n, n)
    sigma : float
        The shift of the factorization.
    solve : callable
        ``x ↦ (A − σB)⁻¹ x`` for vectors and ``(n, r)`` blocks.
    lam, vec : arrays
        The eigenpairs found (ascending; B-orthonormal columns).
    k : int
        Eigenvalues requested.
    tol, seed, max_rounds
        As for :func:`deflation_check`.

    Raises
    ------
    EigenNoConvergence
        The deflation check did not converge, or the inertia count disagrees
        with the completed spectrum.
    """
    recovered = 0
    count = point = None
    if check != "none":
        lam, vec, recovered = deflation_check(b, sigma, solve, lam, vec, k, tol=tol, seed=seed, max_rounds=max_rounds)
    if check == "inertia":
        count, point = inertia_check(a, b, lam, k)
        if count is not None and count > np.count_nonzero(lam < point):
            lam, vec, more = deflation_check(
                b, sigma, solve, lam, vec, k, tol=tol, seed=seed + 1, max_rounds=max_rounds, limit=point
            )
            recovered += more
        if count is not None and count != np.count_nonzero(lam < point):
            raise EigenNoConvergence(
                f"inertia says {count} eigenvalues lie below {point:.6g}, the solver found "
                f"{np.count_nonzero(lam < point)}",
                eigenvalues=lam[:k],
            )
    return Completion(lam, vec, recovered, count, point)


def deflation_check(
    b: sp.sparray,
    sigma: float,
    solve: Solve,
    lam: np.ndarray,
    vec: np.ndarray,
    k: int,
    *,
    tol: float,
    seed: int,
    max_rounds: int,
    limit: float | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Add eigenpairs missing below ``limit`` (default: the current λ_k) by deflated block Lanczos.

    A short run locates the top of the deflated operator's spectrum (Ritz
    values of the dominant end converge quickly, even inside clusters); only
    if it lies below the bound are the missing eigenpairs computed to full
    accuracy and added.

    Parameters
    ----------
    b : sparse (n, n)
    sigma : float
        The shift of the factorization behind ``solve``.
    solve : callable
        ``x ↦ (A − σB)⁻¹ x`` for vectors and ``(n, r)`` blocks.
    lam, vec : arrays
        The eigenpairs found: ascending eigenvalues, B-orthonormal vectors (columns).
    k : int
        Eigenvalues requested.
    tol : float
        Residual tolerance of the Lanczos runs.
    seed : int
        Round ``r`` starts its probe from seed ``seed + 1000 + r`` and its
        computation of missing pairs from ``seed + 2000 + r``.
    max_rounds : int
        Rounds (probe, then add what is missing) before giving up.
    limit : float, optional
        Look for eigenvalues below this instead of below λ_k.

    Returns
    -------
    eigenvalues, eigenvectors : arrays
        Completed and sorted.
    n_added : int

    Raises
    ------
    EigenNoConvergence
        A probe or the computation of a missing pair did not converge, or
        pairs were still missing after ``max_rounds`` rounds.
    """
    n = b.shape[0]
    added = 0
    for rnd in range(max_rounds):
        nchk = min(4, n - vec.shape[1] - 16)
        if nchk < 1:
            return lam, vec, added
        deflate = (vec, b @ vec)
        bound = lam[min(k, len(lam)) - 1] if limit is None else limit
        top = _deflated_top(solve, b, sigma, deflate, nchk, bound, tol=tol, seed=seed + 1000 + rnd, found=lam[:k])
        if top is None or top >= bound * (1 - 1e-9):
            return lam, vec, added
        # something is missing: compute the missing eigenpairs properly
        mu, x = _missing_pairs(solve, b, sigma, deflate, nchk, bound, tol=tol, seed=seed + 2000 + rnd, found=lam[:k])
        lam = np.concatenate([lam, mu])
        vec = np.concatenate([vec, x], axis=1)
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        added += len(mu)
        logger.info("deflation round %d: added eigenvalue(s) %s", rnd, np.array2string(mu, precision=8))
    raise EigenNoConvergence(
        f"the completeness check was still finding missing eigenvalues after {max_rounds} rounds",
        eigenvalues=lam[:k],
    )


def _deflated_top(
    solve: Solve,
    b: sp.sparray,
    sigma: float,
    deflate: tuple[np.ndarray, np.ndarray],
    nchk: int,
    bound: float,
    *,
    tol: float,
    seed: int,
    found: np.ndarray,
) -> float | None:
    """The top of the deflated spectrum, ≥ the lowest eigenvalue not yet found; ``None``: nothing is missing.

    Located loosely first (:data:`LOOSE_VALUE_TOL`), tightly only if it is
    close to ``bound``.  ``found`` is what a failure reports.
    """
    for value_tol in (LOOSE_VALUE_TOL, 1e-11):
        probe = block_lanczos(
            solve,
            b,
            1,
            block=nchk,
            basis=8 * nchk,
            tol=tol,
            seed=seed,
            deflate=deflate,
            value_tol=value_tol,
            max_restarts=PROBE_RESTARTS,
        )
        if not probe.converged:
            if value_tol < LOOSE_VALUE_TOL:
                # the loose probe put the lowest missing eigenvalue, if any, within ~1e-5 of λ_k: inside
                # the cluster at the top, where adding a copy moves no value by more than that
                logger.info("completeness: the top cluster at %.10g is complete to ~1e-5 relative", bound)
                return None
            raise EigenNoConvergence("the completeness check did not converge", eigenvalues=found)
        top = sigma + 1.0 / probe.nu[0]  # ≥ the lowest eigenvalue not yet found
        if top >= bound * (1 + 10 * value_tol) or top < bound * (1 - 1e-9):
            break
    return top


def _missing_pairs(
    solve: Solve,
    b: sp.sparray,
    sigma: float,
    deflate: tuple[np.ndarray, np.ndarray],
    nchk: int,
    bound: float,
    *,
    tol: float,
    seed: int,
    found: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The converged eigenpairs of the deflated operator below ``bound``: eigenvalues and vectors."""
    res = block_lanczos(solve, b, nchk, block=nchk, basis=10 * nchk, tol=tol, seed=seed, deflate=deflate)
    mu = sigma + 1.0 / res.nu
    new = np.flatnonzero((mu < bound - 1e-9 * abs(bound)) & (res.residuals <= tol))
    if not res.converged and len(new) == 0:
        raise EigenNoConvergence("the completeness check could not converge a missing eigenpair", eigenvalues=found)
    return mu[new], res.x[:, new]


def inertia_check(a: sp.sparray, b: sp.sparray, lam: np.ndarray, k: int) -> tuple[int | None, float | None]:
    """Count the eigenvalues below a point in the first clear gap above λ_k (Sylvester's law of inertia).

    Parameters
    ----------
    a, b : sparse (n, n)
    lam : array
        Computed eigenvalues, ascending, including some above λ_k (a margin).
    k : int

    Returns
    -------
    count : int or None
        :func:`shapedna.solve.count_eigenvalues_below` at ``point``; None if
        there is no clear gap among the computed values above λ_k, or the
        count is unavailable for this matrix.
    point : float or None
        Midpoint of the gap.
    """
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
