"""Exact Laplace–Beltrami spectra of simple shapes, for tests and benchmarks."""

from __future__ import annotations

import numpy as np

__all__ = [
    "GWW_DRUMS",
    "L_SHAPE",
    "L_SHAPE_LAMBDA1",
    "SLIT_SQUARE",
    "annulus_eigenvalues",
    "ball_eigenvalues",
    "box_eigenvalues",
    "disk_eigenvalues",
    "flat_torus_eigenvalues",
    "gww_eigenvalues",
    "hemisphere_eigenvalues",
    "rectangle_eigenvalues",
    "shell_eigenvalues",
    "solid_cylinder_eigenvalues",
    "sphere_eigenvalues",
]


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

    Modes with n ≥ 1 are double (cos nθ and sin nθ).  Orders are added until
    the first zero of the next order lies beyond the k-th value found (the
    first zero grows with the order), so no eigenvalue below it is missed.
    """
    from scipy.special import jn_zeros, jnp_zeros

    bc = _check_bc(bc)
    # per order, zeros up to well beyond λ_k ≈ 4k (Weyl, unit disk): the m-th zero is about mπ
    nz = int(np.ceil(np.sqrt(k))) + 3
    vals: list[float] = [0.0] if bc == "neumann" else []
    n = 0
    while True:
        z = jn_zeros(n, nz) if bc == "dirichlet" else jnp_zeros(n, nz)  # J0' zeros exclude the 0 at the origin
        if len(vals) >= k and z[0] ** 2 > np.sort(vals)[k - 1]:
            break
        vals.extend(np.repeat(z**2, 1 if n == 0 else 2))
        n += 1
    return np.sort(np.asarray(vals))[:k] / radius**2


def flat_torus_eigenvalues(k: int, a: float = 1.0, b: float = 1.0) -> np.ndarray:
    """The ``k`` lowest eigenvalues 4π²((m/a)² + (n/b)²), m, n ∈ ℤ, of the flat torus ``ℝ²/(aℤ × bℤ)``."""
    n = int(np.ceil(np.sqrt(k))) + 3
    m_, n_ = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1))
    vals = np.sort((4 * np.pi**2 * ((m_ / a) ** 2 + (n_ / b) ** 2)).ravel())
    return vals[:k]


def hemisphere_eigenvalues(k: int, radius: float = 1.0, bc: str = "dirichlet") -> np.ndarray:
    """l(l+1)/r² with multiplicity l (Dirichlet: Y_l^m with l + m odd) or l + 1 (Neumann: l + m even)."""
    bc = _check_bc(bc)
    vals: list[float] = []
    ll = 0
    while len(vals) < k:
        mult = ll if bc == "dirichlet" else ll + 1
        vals.extend([ll * (ll + 1.0)] * mult)
        ll += 1
    return np.asarray(vals[:k]) / radius**2


def annulus_eigenvalues(k: int, a: float = 0.5, b: float = 1.0, bc: str = "dirichlet") -> np.ndarray:
    """The ``k`` lowest eigenvalues of the annulus ``a ≤ r ≤ b`` (double for angular number n ≥ 1).

    Roots κ of ``J_n(κa) Y_n(κb) − J_n(κb) Y_n(κa)`` (Dirichlet) or of the same
    cross product of derivatives (Neumann, plus λ = 0), bracketed on a fine
    grid and refined by Brent's method; λ = κ².
    """
    from scipy.optimize import brentq
    from scipy.special import jv, jvp, yv, yvp

    bc = _check_bc(bc)
    # Weyl: κ_k ≈ √(4πk / area); twice that plus a few radial roots' spacing is safely beyond κ_k
    kmax = 2.0 * np.sqrt(4 * np.pi * k / (np.pi * (b * b - a * a))) + 3 * np.pi / (b - a)
    grid = np.linspace(1e-6, kmax, 8000)
    vals: list[float] = [0.0] if bc == "neumann" else []
    for n in range(0, 4 * k):
        if bc == "dirichlet":

            def f(x, n=n):
                return jv(n, x * a) * yv(n, x * b) - jv(n, x * b) * yv(n, x * a)
        else:

            def f(x, n=n):
                return jvp(n, x * a) * yvp(n, x * b) - jvp(n, x * b) * yvp(n, x * a)

        with np.errstate(all="ignore"):  # Y_n overflows near 0 for large n; those points have no sign change
            fx = f(grid)
        idx = np.flatnonzero(np.sign(fx[:-1]) * np.sign(fx[1:]) < 0)
        roots = [brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15) for i in idx]
        # the lowest root grows with n: once it is beyond the k-th value found, no larger n contributes
        if not roots or (len(vals) >= k and roots[0] ** 2 > np.sort(vals)[k - 1]):
            break
        vals.extend(np.repeat(np.square(roots), 1 if n == 0 else 2))
    return np.sort(np.asarray(vals))[:k]


def ball_eigenvalues(k: int, radius: float = 1.0, bc: str = "dirichlet") -> np.ndarray:
    """The ``k`` lowest eigenvalues of the solid ball: squared zeros of the spherical Bessel functions.

    Dirichlet: zeros of ``j_l``; Neumann: zeros of ``j_l'`` (plus λ = 0); each with multiplicity ``2l + 1``.
    """
    from scipy.optimize import brentq
    from scipy.special import spherical_jn

    bc = _check_bc(bc)
    # Weyl: N(λ) ≈ V λ^(3/2) / (6π²) ⇒ κ_k ≈ (9π k / 2)^(1/3) for the unit ball; scan well beyond
    kmax = 2.0 * (4.5 * np.pi * k) ** (1 / 3) + 10.0
    grid = np.linspace(1e-6, kmax, 20000)
    vals: list[float] = [0.0] if bc == "neumann" else []
    for ll in range(0, 10 * int(kmax) + 10):

        def f(x, ll=ll):
            return spherical_jn(ll, x, derivative=(bc == "neumann"))

        fx = f(grid)
        idx = np.flatnonzero(np.sign(fx[:-1]) * np.sign(fx[1:]) < 0)
        roots = [brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15) for i in idx]
        if bc == "neumann" and ll == 1:  # j_1'(x) → 1/3 at 0: no spurious root there
            roots = [r for r in roots if r > 1e-3]
        if not roots or (len(vals) >= k and roots[0] ** 2 > np.sort(vals)[k - 1]):
            break
        vals.extend(np.repeat(np.square(roots), 2 * ll + 1))
    return np.sort(np.asarray(vals))[:k] / radius**2


def box_eigenvalues(a: float, b: float, c: float, k: int, bc: str = "dirichlet") -> np.ndarray:
    """The ``k`` lowest eigenvalues π²((l/a)² + (m/b)² + (n/c)²) of the box (l, m, n ≥ 1 Dirichlet, ≥ 0 Neumann)."""
    lo = 1 if _check_bc(bc) == "dirichlet" else 0
    n = lo + int(np.ceil(3 * k ** (1 / 3))) + 4
    ll, mm, nn = np.meshgrid(*(np.arange(lo, lo + n),) * 3, indexing="ij")
    vals = np.sort((np.pi**2 * ((ll / a) ** 2 + (mm / b) ** 2 + (nn / c) ** 2)).ravel())
    return vals[:k]


def solid_cylinder_eigenvalues(k: int, radius: float = 1.0, height: float = 2.0, bc: str = "dirichlet") -> np.ndarray:
    """The ``k`` lowest eigenvalues of the solid cylinder: disk eigenvalues plus ``(nπ/height)²``.

    Dirichlet: the disk's Dirichlet values with n ≥ 1; Neumann: its Neumann values with n ≥ 0.
    """
    bc = _check_bc(bc)
    disk = disk_eigenvalues(k, radius, bc)
    lo = 1 if bc == "dirichlet" else 0
    axial = (np.pi * np.arange(lo, lo + k) / height) ** 2
    return np.sort((disk[:, None] + axial[None, :]).ravel())[:k]


def shell_eigenvalues(k: int, a: float = 0.5, b: float = 1.0, bc: str = "dirichlet") -> np.ndarray:
    """The ``k`` lowest eigenvalues of the spherical shell ``a ≤ |x| ≤ b``, each with multiplicity ``2l + 1``.

    Roots κ of ``j_l(κa) y_l(κb) − j_l(κb) y_l(κa)`` (Dirichlet) or of the same
    cross product of derivatives (Neumann, plus λ = 0), bracketed on a fine
    grid and refined by Brent's method; λ = κ².
    """
    from scipy.optimize import brentq
    from scipy.special import spherical_jn, spherical_yn

    bc = _check_bc(bc)
    der = bc == "neumann"
    # Weyl: N(λ) ≈ V λ^(3/2) / (6π²); scan to twice κ_k plus a few radial spacings
    vol = 4 / 3 * np.pi * (b**3 - a**3)
    kmax = 2.0 * (6 * np.pi**2 * k / vol) ** (1 / 3) + 3 * np.pi / (b - a)
    grid = np.linspace(1e-6, kmax, 20000)
    vals: list[float] = [0.0] if der else []
    for ll in range(0, 10 * int(kmax * b) + 10):

        def f(x, ll=ll):
            return spherical_jn(ll, x * a, der) * spherical_yn(ll, x * b, der) - spherical_jn(
                ll, x * b, der
            ) * spherical_yn(ll, x * a, der)

        with np.errstate(all="ignore"):  # y_l overflows near 0 for large l; no sign change there
            fx = f(grid)
        good = np.isfinite(fx)
        idx = np.flatnonzero(good[:-1] & good[1:] & (np.sign(fx[:-1]) * np.sign(fx[1:]) < 0))
        roots = [brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15) for i in idx]
        if not roots or (len(vals) >= k and roots[0] ** 2 > np.sort(vals)[k - 1]):
            break
        vals.extend(np.repeat(np.square(roots), 2 * ll + 1))
    return np.sort(np.asarray(vals))[:k]


# -- polygons with published reference values (no closed form) ---------------------------------------------

#: The L-shaped drum ``[−1, 1]² \ [0, 1] × [−1, 0]`` (one 270° corner), counter-clockwise.
L_SHAPE = np.array([[-1, -1], [0, -1], [0, 0], [1, 0], [1, 1], [-1, 1]], dtype=np.float64)
#: Its first Dirichlet eigenvalue (Trefethen & Betcke 2006, digits beyond float64 dropped).
L_SHAPE_LAMBDA1 = 9.6397238440219410527
#: The Gordon–Webb–Wolpert isospectral drums with legs 1 (two 270° and two 135° corners each).
GWW_DRUMS = (
    np.array([[0, 0], [0, 1], [2, 3], [2, 2], [3, 2], [2, 1], [1, 1], [1, 0]], dtype=np.float64),
    np.array([[1, 0], [0, 1], [0, 2], [2, 2], [2, 3], [3, 2], [2, 1], [1, 1]], dtype=np.float64),
)
#: Driscoll, SIAM Review 39 (1997), Table 1: the first 25 Dirichlet eigenvalues for legs 2 (λ9 = 5π²/4).
_DRISCOLL_LEGS_2 = np.array(
    [2.53794399980, 3.65550971352, 5.17555935622, 6.53755744376, 7.24807786256, 9.20929499840, 10.5969856913,
     11.5413953956, 12.3370055014, 13.0536540557, 14.3138624643, 15.8713026200, 16.9417516880, 17.6651184368,
     18.9810673877, 20.8823950433, 21.2480051774, 22.2328517930, 23.7112974848, 24.4792340693, 24.6740110027,
     26.0802400997, 27.3040189211, 28.1751285815, 29.5697729132]
)  # fmt: skip
#: The square ``[−1, 1]²`` slit from its centre to the middle of its right side: the slit's two sides are
#: separate vertices at (1, 0).  No published values; λ2 = 5π²/4 and λ4 = 2π² are exact.
SLIT_SQUARE = np.array([[1, 0], [1, 1], [-1, 1], [-1, -1], [1, -1], [1, 0], [0, 0]], dtype=np.float64)


def gww_eigenvalues(k: int = 25) -> np.ndarray:
    """The first ``k`` ≤ 25 Dirichlet eigenvalues shared by the two :data:`GWW_DRUMS` (legs 1: 4 × Driscoll's)."""
    if not 1 <= k <= len(_DRISCOLL_LEGS_2):
        raise ValueError(f"Driscoll's table has the first {len(_DRISCOLL_LEGS_2)} eigenvalues, not {k}")
    return 4.0 * _DRISCOLL_LEGS_2[:k]
