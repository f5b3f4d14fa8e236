"""What every solver path does to the eigenpairs it computed: backward errors, verification, a deterministic sign.

:func:`verify_pairs` is the check that no path may skip: it measures each
pair against the shift-inverted problem that the solvers actually solve,
in the norms in which their accuracy is defined, so that a sliver (a cell
whose stiffness entries are 10⁸ times the others) can neither hide a wrong
eigenvalue behind a large ``‖A‖`` nor flag a right one.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from .convergence import EigenNoConvergence

__all__ = [
    "PROBES",
    "VERIFY_FACTOR",
    "VERIFY_FLOOR",
    "b_orthonormality_defect",
    "backward_errors",
    "fix_signs",
    "shift_invert_residuals",
    "verify_pairs",
]

logger = logging.getLogger(__name__)

#: A result passes :func:`verify_pairs` when every shift-invert residual and the B-orthonormality
#: defect are at most ``max(VERIFY_FACTOR · tol, VERIFY_FLOOR)``.  The Lanczos iterations stop at
#: residuals below ``tol`` by their own (Krylov-relation) estimate; measured explicitly they stayed
#: below ``tol`` on every test mesh, so a factor 10 leaves room for rounding and nothing else.
VERIFY_FACTOR = 10.0
#: Random combinations of the residuals that :func:`verify_pairs` probes with one block solve.
PROBES = 8
#: Residuals this small are round-off on badly conditioned meshes (a 20×20 square with a boundary
#: sliver of height 5e-10 reaches 4e-10), whatever the requested ``tol``.
VERIFY_FLOOR = 1e-8


def backward_errors(
    a: sp.sparray,
    b: sp.sparray,
    lam: np.ndarray,
    vecs: np.ndarray,
    *,
    residual: np.ndarray | None = None,
) -> np.ndarray:
    """Normwise backward errors of eigenpairs of ``A u = λ B u``.

    Parameters
    ----------
    a, b : sparse (n, n)
    lam : (m,) array
        Eigenvalues.
    vecs : (n, m) array
        Eigenvectors (columns).
    residual : (n, m) array, optional
        ``A @ vecs − (B @ vecs) · lam`` if already computed.

    Returns
    -------
    (m,) array
        ``‖Au − λBu‖ / ((‖A‖₁ + |λ| ‖B‖₁) ‖u‖)`` for each pair.  Small for
        every pair of a mesh with one sliver, right or wrong, since the
        sliver makes ``‖A‖₁`` huge: :func:`shift_invert_residuals` is the measure to trust.
    """
    na = float(abs(a).sum(axis=0).max())
    nb = float(abs(b).sum(axis=0).max())
    num = np.linalg.norm(a @ vecs - (b @ vecs) * lam if residual is None else residual, axis=0)
    return num / ((na + np.abs(lam) * nb) * np.linalg.norm(vecs, axis=0))


def shift_invert_residuals(
    b: sp.sparray,
    solve: Callable[[np.ndarray], np.ndarray],
    residual: np.ndarray,
    vecs: np.ndarray,
    bv: np.ndarray,
) -> np.ndarray:
    """Relative residuals of eigenpairs in the shift-inverted problem: ``‖(A − σB)⁻¹ r‖_B / ‖u‖_B``.

    With ``OP = (A − σB)⁻¹B`` (self-adjoint in the B-inner product) and
    ``ν = 1/(λ − σ)``, the residual ``r = Au − λBu`` gives
    ``OP u − ν u = −ν (A − σB)⁻¹ r``, so this is ``‖OP u − ν u‖_B / (ν ‖u‖_B)``:
    some eigenvalue ``λ*`` lies within about this times ``λ − σ`` of ``λ``
    (for ``σ`` below the spectrum).  It is the quantity the Lanczos tolerance
    bounds, and it does not depend on ``‖A‖``.

    Parameters
    ----------
    b : sparse (n, n)
    solve : callable
        ``x ↦ (A − σB)⁻¹ x`` for ``(n, m)`` blocks, from an independent factorization.
    residual : (n, m) array
        ``A u − λ B u`` for each pair.
    vecs, bv : (n, m) arrays
        The eigenvectors and B times them.

    Returns
    -------
    (m,) array
        NaN where the computation broke down (counts as a failure).
    """
    z = solve(residual)
    num = np.einsum("ij,ij->j", z, b @ z)
    den = np.einsum("ij,ij->j", vecs, bv)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sqrt(np.where(num >= 0, num, np.nan) / den)


def b_orthonormality_defect(vecs: np.ndarray, bv: np.ndarray) -> float:
    """``max |UᵀBU − I|``: how far the eigenvectors are from B-orthonormal (NaN propagates)."""
    g = vecs.T @ bv
    return float(np.max(np.abs(g - np.eye(g.shape[0])), initial=0.0))


def verify_pairs(
    a: sp.sparray,
    b: sp.sparray,
    solve: Callable[[np.ndarray], np.ndarray],
    lam: np.ndarray,
    vecs: np.ndarray,
    *,
    tol: float,
    method: str,
) -> np.ndarray:
    """Check computed eigenpairs explicitly; return their normwise backward errors.

    Every pair must have a :func:`shift_invert_residuals` value, and the
    vectors a :func:`b_orthonormality_defect`, of at most
    ``limit = max(VERIFY_FACTOR · tol, VERIFY_FLOOR)``: then each eigenvalue is
    within that relative distance (of ``λ − σ``) of a true one, and no two
    vectors are copies of one eigenvector (which would fake a multiplicity).

    The residuals of more than :data:`PROBES` pairs are first probed together:
    ``PROBES`` Gaussian combinations of them (one block solve instead of k
    solves) estimate ``Σ_i ρ_i²`` without bias.  An estimate below ``limit²``
    accepts the result; a pair 10× over the limit passes that only with
    probability ``P(χ²₈ < 0.08) ≈ 1e-7``.  Otherwise every pair is measured.

    Parameters
    ----------
    a, b : sparse (n, n)
    solve : callable
        ``x ↦ (A − σB)⁻¹ x`` (the shift of the solver that computed the pairs, or any below the spectrum).
    lam : (m,) array
        Eigenvalues, ascending.
    vecs : (n, m) array
        Eigenvectors, B-orthonormal.
    tol : float
        The solver's residual tolerance.
    method : str
        The solver, for the message.

    Returns
    -------
    (m,) array
        :func:`backward_errors` of the pairs (``SolverInfo.max_residual``).

    Raises
    ------
    EigenNoConvergence
        Some pair fails; carries the eigenvalues (and vectors) of the pairs that pass.
    """
    bv = b @ vecs
    r = a @ vecs
    r -= bv * lam
    errors = backward_errors(a, b, lam, vecs, residual=r)
    defect = b_orthonormality_defect(vecs, bv)
    limit = max(VERIFY_FACTOR * tol, VERIFY_FLOOR)
    if len(lam) > PROBES and defect <= limit:
        g = np.random.default_rng(0).standard_normal((len(lam), PROBES))
        z = solve(r @ g)
        estimate = float(np.einsum("ij,ij->", z, b @ z)) / PROBES
        logger.debug("%s: probed Σρ² %.1e, B-orthonormality defect %.1e", method, estimate, defect)
        if estimate <= limit**2:  # NaN fails
            return errors
    residuals = shift_invert_residuals(b, solve, r, vecs, bv)
    logger.debug("%s: largest residual %.1e, B-orthonormality defect %.1e", method, np.max(residuals), defect)
    good = residuals <= limit  # NaN fails
    if good.all() and defect <= limit:
        return errors
    if not good.all():
        worst = int(np.argmax(np.where(good, -np.inf, np.nan_to_num(residuals, nan=np.inf))))
        what = (
            f"{int((~good).sum())} of {len(lam)} eigenpairs fail the residual check "
            f"(‖(A − σB)⁻¹(Au − λBu)‖_B / ‖u‖_B = {residuals[worst]:.1e} > {limit:.0e} at λ = {lam[worst]:.6g})"
        )
    else:
        what = f"the eigenvectors are not B-orthonormal (max |UᵀBU − I| = {defect:.1e} > {limit:.0e})"
        good[:] = False
    raise EigenNoConvergence(
        f"the {method} eigensolver's result failed verification: {what}; the matrices are probably "
        "badly conditioned (slivers or nearly degenerate cells: repair or remesh the shape)",
        eigenvalues=lam[good],
        eigenvectors=vecs[:, good],
    )


def fix_signs(vecs: np.ndarray) -> np.ndarray:
    """Make each vector's (column's) largest-magnitude entry positive: a deterministic sign."""
    idx = np.argmax(np.abs(vecs), axis=0)
    s = np.sign(vecs[idx, np.arange(vecs.shape[1])])
    s[s == 0] = 1
    return vecs * s
