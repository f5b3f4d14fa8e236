"""Exact Laplace–Beltrami spectra of simple shapes, for tests and benchmarks."""

from __future__ import annotations

import numpy as np

__all__ = ["disk_eigenvalues", "flat_torus_eigenvalues", "rectangle_eigenvalues", "sphere_eigenvalues"]


def _check_bc(bc: str) -> str:
    bc = bc.lower()
    if bc not in ("dirichlet", "neumann"):
        raise ValueError(f"boundary condition must be 'dirichlet' or 'neumann', got {bc!r}")
    return bc


def rectangle_eigenvalues(a: float, b: float, k: int, bc: str = "dirichlet") -> np.ndarray:
    """The ``k`` lowest eigenvalues π²((m/a)² + (n/b)²) of the rectangle ``[0,a]×[0,b]``.

    Dirichlet: m, n ≥ 1; Neumann: m, n ≥ 0 (so the first is 0).
    """
    lo = 1 if _check_bc(bc) == "dirichlet" else 0
    n = lo + int(np.ceil(2 * np.sqrt(k))) + 4
    m_, n_ = np.meshgrid(np.arange(lo, lo + n), np.arange(lo, lo + n))
    vals = np.sort((np.pi**2 * ((m_ / a) ** 2 + (n_ / b) ** 2)).ravel())
    return vals[:k]


def sphere_eigenvalues(k: int, radius: float = 1.0) -> np.ndarray:
    """The ``k`` lowest eigenvalues l(l+1)/r² of the round sphere, each with multiplicity 2l+1."""
    lmax = int(np.ceil(np.sqrt(k))) + 1
    vals = np.concatenate([np.full(2 * ll + 1, ll * (ll + 1.0)) for ll in range(lmax + 1)])
    return vals[:k] / radius**2


def disk_eigenvalues(k: int, radius: float = 1.0, bc: str = "dirichlet") -> np.ndarray:
    """The ``k`` lowest eigenvalues of the disk: squared zeros of J_n (Dirichlet) or J_n' (Neumann).

    Modes with n ≥ 1 are double (cos nθ and sin nθ).
    """
    from scipy.special import jn_zeros, jnp_zeros

    bc = _check_bc(bc)
    nz = int(np.ceil(np.sqrt(k))) + 3
    vals: list[float] = [0.0] if bc == "neumann" else []
    for n in range(nz + 3):
        if bc == "dirichlet":
            z = jn_zeros(n, nz)
        else:
            z = jnp_zeros(n, nz) if n > 0 else jnp_zeros(0, nz)  # J0' zeros exclude 0
        vals.extend(np.repeat(z**2, 1 if n == 0 else 2))
    return np.sort(np.asarray(vals))[:k] / radius**2


def flat_torus_eigenvalues(k: int, a: float = 1.0, b: float = 1.0) -> np.ndarray:
    """The ``k`` lowest eigenvalues 4π²((m/a)² + (n/b)²), m, n ∈ ℤ, of the flat torus ``ℝ²/(aℤ × bℤ)``."""
    n = int(np.ceil(np.sqrt(k))) + 3
    m_, n_ = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1))
    vals = np.sort((4 * np.pi**2 * ((m_ / a) ** 2 + (n_ / b) ** 2)).ravel())
    return vals[:k]
