"""The heat-trace fit: cut in the last gap, incomplete-gamma Weyl remainders, error bounds.

Used by :func:`shapedna.fingerprint.heat_trace_invariants` for exact eigenvalues
and, with the finite-element error column of degree p and the tolerances
:data:`FEM_TOLERANCES`, for finite-element spectra.  The spectrum is cut in its last gap (Λ
between two distinct eigenvalues, so no multiplet is cut) and the cut is
accounted for exactly: ``Σ_{λ<Λ} e^(−λt) − N(Λ) e^(−Λt)`` is fitted by
``Σ c_α t^α P(1 − α, Λt)`` (``P`` the regularized incomplete gamma, continued to
the half-integer α > 1 of the boundary's curvature terms; every fitted term gets
its own Weyl remainder).  Two things are left after the fit, and both set the
weights of the least squares, ``σ(t) = F e^(−Λt) + δ·Z(t)``:

* the fluctuation of the counting function beyond Λ,
  ``t ∫_Λ^∞ (N − N̄) e^(−λt) dλ`` with ``|N − N̄| ≤ F``, F the largest deviation
  of the top fifth of the spectrum from its Weyl fit;
* a relative tolerance δ ∈ :data:`TOLERANCES` (1e-13 … 1e-9) within which the
  expansion is asked to describe the data.  At ``Λt ≳ 30`` the tail is below
  round-off and only δ is left; a small δ asks for many terms, a large one
  accepts a fit whose misfit then enters its bound.

Each window ``t ∈ [a, r·a]/Λ`` (``a`` 8–30, ``r`` 1.5–6) is fitted with 1–5
correction terms for every δ; a fit is accepted when its weighted residual is
within :data:`RESIDUAL_FACTOR` (the data are the expansion within σ).  Its error
bound is σ carried through the least squares as a worst case — the tail as
``F ∫ |Σ_i p_i t_i e^(−Λt_i − s t_i)| ds`` over the shapes a fluctuation bounded
by F can take, the tolerance as ``Σ_i |p_i| δ Z(t_i)`` — plus
:data:`TRUNCATION_FACTOR` times the change when one more term is fitted.

The expansion misses the periodic orbits: an orbit of length ℓ adds a term of
order ``e^(−ℓ²/4t)`` (the bouncing ball between the circles of an annulus,
ℓ = 2(b − a)), smooth enough to be half absorbed by the power terms and so to
pass the residual test.  Their lengths are read off the spectrum itself (the
length spectrum ``|Σ g(k_i) e^(i k_i ℓ)|``, ``k = √λ``, with the smooth Weyl part
removed, :func:`shortest_orbit`), and a fit with tolerance δ is used only where
``e^(−ℓ²/4t) ≤ δ`` over its window.

Per invariant the accepted fit with the smallest bound is taken, widened to
cover every accepted fit whose bound is within :data:`CONSISTENCY_FACTOR` of it.
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["exact_estimates", "last_gap", "shortest_orbit"]

WINDOW_STARTS = (8.0, 10.0, 12.0, 14.0, 16.0, 20.0, 25.0, 30.0)  # a: windows [a, r·a] / Λ
WINDOW_RATIOS = (1.5, 2.0, 2.5, 3.0, 4.0, 6.0)  # r
EXTRA_TERMS = (1, 2, 3, 4, 5)  # correction terms after c₀ (one more is fitted for the truncation)
#: relative tolerances δ of the expansion, each a fit of its own (the weights σ = F e^(−Λt) + δ Z)
TOLERANCES = (1e-13, 1e-12, 1e-11, 1e-10, 1e-9)
#: finite-element spectra: their eigenvalues deviate from the fitted error model by more than round-off
FEM_TOLERANCES = (1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4)
#: the fitted finite-element error model ``λ_h − λ ∝ λ^(p+1)`` is trusted to this fraction of the error it fitted
#: (on the P3 sphere, whose exact spectrum is known, it misses the error's heat trace by 8–31 % over the windows)
FEM_MODEL_FACTOR = 0.5
#: a fit is accepted when its residual, weighted by 1/σ, is within this factor (RMS)
RESIDUAL_FACTOR = 2.0
#: the truncation error is bounded by this multiple of the change when one more term is fitted
TRUNCATION_FACTOR = 2.0
#: fits whose bound is within this factor of the best one must agree with it to within the reported bound
CONSISTENCY_FACTOR = 3.0
SAMPLES = 40  # sample times per window
TAIL_NODES = 300  # nodes of the integral over the fluctuation's shapes
#: 4-term Blackman–Harris taper of the length spectrum (side lobes below 1e-4)
TAPER = (0.35875, -0.48829, 0.14128, -0.01168)


def last_gap(lam: np.ndarray) -> tuple[int, float]:
    """Eigenvalues kept (those below the last gap, so no cluster is cut) and the cut Λ in that gap."""
    gaps = np.flatnonzero(np.diff(lam) > 1e-9 * lam[-1])
    if len(gaps) == 0:
        raise ValueError("the eigenvalues have no gap: cannot cut the spectrum between two of them")
    k = int(gaps[-1]) + 1
    return k, 0.5 * float(lam[k - 1] + lam[k])


def _upper_gamma_q(a: float, x: np.ndarray) -> np.ndarray:
    """The regularized upper incomplete gamma ``Q(a, x) = Γ(a, x)/Γ(a)``, continued to a ≤ 0 (0 at a = 0, −1, …)."""
    from scipy.special import gamma, gammaincc

    if a > 0:
        return gammaincc(a, x)
    if float(a).is_integer():
        return np.zeros_like(x)
    return _upper_gamma_q(a + 1, x) - x**a * np.exp(-x) / gamma(a + 1)


def _cut_column(alpha: float, t: np.ndarray, cut: float) -> np.ndarray:
    """The part of the heat-trace term ``t^α`` carried by the eigenvalues below ``cut``: ``t^α P(1 − α, Λt)``.

    The term ``t^α`` belongs to the smooth counting function ``λ^(−α)/Γ(1 − α)``;
    summing ``e^(−λt)`` over it up to Λ, counted as ``e^(−Λt) N(Λ) + t ∫₀^Λ N e^(−λt) dλ``,
    leaves ``t^α (1 − Q(1 − α, Λt))`` (``t^α`` itself for α = 1, 2, …, which have no density).
    """
    return t**alpha * (1.0 - _upper_gamma_q(1.0 - alpha, cut * t))


def _taper(u: np.ndarray) -> np.ndarray:
    return sum(c * np.cos(2 * np.pi * j * u) for j, c in enumerate(TAPER))


def _weyl_fit(lam: np.ndarray, count: int) -> np.ndarray:
    """Least-squares ``N(λ) ≈ c₀ λ + c₁ √λ + c₂`` on the upper half of the kept spectrum (midpoints of the steps)."""
    half = np.arange(count // 2, count)
    basis = np.column_stack([lam[half], np.sqrt(lam[half]), np.ones(len(half))])
    coef, *_ = np.linalg.lstsq(basis, half + 0.5, rcond=None)
    return coef


def shortest_orbit(lam: np.ndarray, count: int, cut: float, longest: float) -> float:
    """A lower estimate of the shortest periodic orbit below ``longest`` seen in the spectrum (``inf``: none).

    The oscillating part of the counting function has a frequency ℓ in ``k = √λ``
    for every periodic orbit of length ℓ (trace formula).  With the kept
    ``k_i`` in ``[K/3, K]`` (``K = √Λ``) tapered by a Blackman–Harris window g,
    ``|Σ g(k_i) e^(i k_i ℓ) − ∫ g e^(ikℓ) dN̄|`` is scanned from three resolutions
    ``2π/(K − K/3)`` on; the first local maximum above half the random-phase
    level ``√Σ g²`` is taken, less half a resolution.
    """
    k = np.sqrt(lam[:count])
    top = np.sqrt(cut)
    low = top / 3
    u = (k - low) / (top - low)
    inside = (u > 0) & (u < 1)
    weights = _taper(u[inside])
    resolution = 2 * np.pi / (top - low)
    ell = np.arange(3 * resolution, longest + resolution, resolution / 8)
    slope, root, _ = _weyl_fit(lam, count)
    kk = np.linspace(low, top, 4000)
    smooth = (2 * slope * kk + root) * _taper((kk - low) / (top - low)) * (kk[1] - kk[0])  # dN̄/dk · g dk
    spectrum = np.abs(np.exp(1j * np.outer(ell, k[inside])) @ weights - np.exp(1j * np.outer(ell, kk)) @ smooth)
    level = 0.5 * np.sqrt(np.sum(weights**2))
    s = spectrum
    peaks = np.flatnonzero((s[1:-1] > level) & (s[1:-1] >= s[:-2]) & (s[1:-1] >= s[2:])) + 1  # local maxima
    return float(ell[peaks[0]] - 0.5 * resolution) if len(peaks) else float("inf")


def _window_fits(
    kept: np.ndarray,
    count: int,
    cut: float,
    t: np.ndarray,
    fluctuation: float,
    *,
    sign: float,
    closed: bool,
    fem_degree: int | None,
    tolerances: tuple[float, ...],
) -> list[list[tuple[np.ndarray, float, np.ndarray]]]:
    """Per tolerance δ, per number of correction terms: (area, [length], c₀), weighted residual, error bound of noise.

    The data ``Σ_{λ<Λ} e^(−λt) − N(Λ) e^(−Λt)`` on the sample times ``t``; see the module docstring.
    With ``fem_degree`` p the column ``−t Λ Σ (λ/Λ)^(p+1) e^(−λt)`` of the finite-element error is fitted too.
    """
    nq = 2 if closed else 3
    heat = np.exp(-np.outer(t, kept))
    z = heat.sum(axis=1) - count * np.exp(-cut * t)
    tail = np.exp(-cut * t)
    alphas = [-1.0] + ([] if closed else [-0.5]) + [0.0]
    alphas += [float(j) if closed else j / 2 for j in range(1, EXTRA_TERMS[-1] + 2)]  # closed: integer powers only
    cols = np.column_stack([_cut_column(a, t, cut) for a in alphas])
    cols[:, 0] /= 4 * np.pi
    if not closed:
        cols[:, 1] *= sign / (8 * np.sqrt(np.pi))
    # the finite-element error column −t Λ Σ (λ/Λ)^(p+1) e^(−λt)
    fem = None if fem_degree is None else -t * cut * (heat @ (kept / cut) ** (fem_degree + 1))
    # the tail's response per unit fluctuation n(Λ + s): t e^(−Λt − st); a worst case integrates |kernel| over s
    s = np.geomspace(1e-3 / t[-1], 60 / t[0], TAIL_NODES)
    response = t * np.exp(-np.outer(s, t)) * tail
    out = []
    for delta in tolerances:
        w = 1.0 / (fluctuation * tail + delta * np.abs(z))
        row = []
        for extra in (*EXTRA_TERMS, EXTRA_TERMS[-1] + 1):
            used = cols[:, : nq + extra] if fem is None else np.column_stack([cols[:, : nq + extra], fem])
            m = used * w[:, None]
            norms = np.linalg.norm(m, axis=0)
            solve = np.linalg.pinv(m / norms, rcond=1e-14) / norms[:, None] * w  # data z → coefficients
            coef = solve @ z
            residual = float(np.sqrt(np.mean(((z - used @ coef) * w) ** 2)))
            noise = fluctuation * np.trapezoid(np.abs(response @ solve.T), s, axis=0) + np.abs(solve) @ (delta * z)
            if fem is not None:  # the fitted error model may be off by FEM_MODEL_FACTOR times the error itself
                noise = noise + FEM_MODEL_FACTOR * np.abs(solve) @ np.abs(coef[-1] * fem)
            row.append((coef[:nq], residual, noise[:nq]))
        out.append(row)
    return out


def exact_estimates(
    lam: np.ndarray, *, sign: float, closed: bool, fem_degree: int | None = None
) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Area, [length], c₀ from exact eigenvalues with their error bounds, and the range of t of the chosen fits.

    Per invariant, the accepted fit with the smallest error bound, widened to the
    fits of comparable bound (see the module docstring).

    Raises
    ------
    ValueError
        No gap to cut in, or no window whose fit is accepted.
    """
    count, cut = last_gap(lam)
    kept = lam[:count]
    nq = 2 if closed else 3
    slope, root, const = _weyl_fit(lam, count)
    top = np.arange(int(0.8 * count), count)
    fluctuation = float(np.max(np.abs(top + 0.5 - (slope * kept[top] + root * np.sqrt(kept[top]) + const))))
    tolerances = TOLERANCES if fem_degree is None else FEM_TOLERANCES
    longest_t = WINDOW_STARTS[-1] * WINDOW_RATIOS[-1] / cut
    # orbits longer than this leave e^(−ℓ²/4t) below the smallest tolerance on every window
    orbit = shortest_orbit(lam, count, cut, np.sqrt(4 * longest_t * np.log(1 / tolerances[0])))
    values, bounds, ranges = [], [], []
    for a, r in itertools.product(WINDOW_STARTS, WINDOW_RATIOS):
        t = np.geomspace(a / cut, r * a / cut, SAMPLES)
        fits = _window_fits(
            kept, count, cut, t, fluctuation, sign=sign, closed=closed, fem_degree=fem_degree, tolerances=tolerances
        )
        for delta, row in zip(tolerances, fits, strict=True):
            if orbit**2 / (4 * t[-1]) < np.log(1 / delta):
                continue  # a periodic orbit reaches the data at this tolerance
            for (coef, residual, noise), (finer, _, _) in itertools.pairwise(row):
                if residual > RESIDUAL_FACTOR:
                    continue  # outside the asymptotic regime, or too few terms for this tolerance
                values.append(coef)
                bounds.append(noise + TRUNCATION_FACTOR * np.abs(coef - finer))
                ranges.append((float(t[0]), float(t[-1])))
    if not values:
        raise ValueError(
            "no window of the heat trace fits its small-t expansion: too few or too inaccurate eigenvalues"
        )
    v, b = np.array(values), np.array(bounds)
    best = np.argmin(b, axis=0)
    cols = np.arange(nq)
    best_value, best_bound = v[best, cols], b[best, cols]
    # the chosen fit must agree with every other fit of comparable bound: the bound covers their differences
    close = b <= CONSISTENCY_FACTOR * best_bound
    best_bound = np.maximum(best_bound, np.max(np.where(close, np.abs(v - best_value), 0.0), axis=0))
    if not np.isfinite(best_bound).all():
        raise ValueError(
            "no window of the heat trace fits its small-t expansion: too few or too inaccurate eigenvalues"
        )
    used = [x for i in set(best.tolist()) for x in ranges[i]]
    return best_value, best_bound, (min(used), max(used))
