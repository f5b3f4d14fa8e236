"""From a spectrum to a fingerprint: drop the zero modes, make it scale-free, truncate, reweight.

Normalizations (all make a shape and its copy scaled by s give the same values):

``"first"``
    divide by the first non-zero eigenvalue (the paper's method 1: exact for
    identification).
``"slope"``
    divide by the slope ``c`` of the line through the origin fitted by least
    squares to ``(i, λ_i)``, ``i = 1..n`` over the values kept:
    ``c = Σ i λ_i / Σ i²`` (method 2; Weyl's law gives ``c ≈ 4π/A`` for surfaces).
``"area"``
    multiply by the true area (surfaces: ``λ·A``) or ``V^(2/3)`` (solids), taken
    from the spectrum's ``measure`` = 1ᵀB1 (method 4).
``"spectral-area"``
    multiply by the area estimated from the spectrum itself by the heat trace
    (method 3; see :mod:`shapedna.fingerprint.invariants`) — for spectra that
    come without their geometry.  Needs a few hundred eigenvalues.
``"none"``
    the eigenvalues as they are.

Zero eigenvalues are dropped by count, not by threshold
(:attr:`shapedna.solve.Spectrum.n_zero_modes`): one per connected component
for Neumann conditions and closed surfaces, none for Dirichlet on a surface
with boundary.  The dropped values are checked to be zero relative to
the first kept one, and a mismatch is an error (it means the component count
or the boundary condition is not what the spectrum says).
"""

from __future__ import annotations

import numpy as np

from ..solve import Spectrum
from .model import Fingerprint

__all__ = ["NORMALIZATIONS", "ZERO_TOLERANCE", "fingerprint", "normalized_rows"]

NORMALIZATIONS = ("first", "slope", "area", "spectral-area", "none")

#: Zero modes must be below this fraction of the first non-zero eigenvalue.
ZERO_TOLERANCE = 1e-6


def normalized_rows(
    eigenvalues: np.ndarray,
    zeros: np.ndarray,
    n: int,
    *,
    normalization: str = "slope",
    reweight: bool = False,
    measure: np.ndarray | None = None,
    dim: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Fingerprint values of many spectra at once (every normalization but ``"spectral-area"``).

    Parameters
    ----------
    eigenvalues : (m, k) array
        One ascending spectrum per row.
    zeros : (m,) int array
        Zero modes to drop in each row (``k ≥ zeros + n``).
    n : int
        Values kept per row.
    normalization, reweight
        As for :func:`fingerprint`.
    measure, dim : (m,) arrays
        Area/volume and dimension of each shape (``"area"`` normalization only).

    Returns
    -------
    values : (m, n) array
    scales : (m,) array
        The factor each row was multiplied by.
    """
    lam = np.asarray(eigenvalues, dtype=np.float64)
    zeros = np.asarray(zeros, dtype=np.intp)
    if len(zeros) and np.all(zeros == zeros[0]):  # the usual case: a slice, no gather
        kept = lam[:, zeros[0] : zeros[0] + n]
    else:
        kept = np.take_along_axis(lam, zeros[:, None] + np.arange(n), axis=1)
    if normalization == "first":
        scales = 1.0 / kept[:, 0]
    elif normalization == "slope":
        i = np.arange(1, n + 1, dtype=np.float64)
        scales = (i @ i) / (kept @ i)
    elif normalization == "area":
        if measure is None or dim is None:
            raise ValueError("area normalization needs the measure and dimension of every shape")
        scales = np.asarray(measure, dtype=np.float64) ** (2.0 / np.asarray(dim, dtype=np.float64))
    elif normalization == "none":
        scales = np.ones(len(lam))
    else:
        raise ValueError(f"normalization {normalization!r} is not available for many spectra at once")
    values = kept * scales[:, None]
    if reweight:
        values = values / np.arange(1, n + 1)
    return values, scales


def fingerprint(
    spectrum: Spectrum, *, normalization: str = "slope", n: int | None = None, reweight: bool = False
) -> Fingerprint:
    """The fingerprint of ``spectrum``.

    Parameters
    ----------
    spectrum : Spectrum
    normalization : {"slope", "first", "area", "spectral-area", "none"}
        See the module docstring.
    n : int, optional
        Number of values kept after dropping zeros (default: all).
    reweight : bool
        Divide value ``i`` (1-based) by ``i``, which weights the low end.

    Raises
    ------
    ValueError
        Unknown normalization, fewer than ``n`` non-zero eigenvalues, or
        zero modes that are not zero.
    """
    if normalization not in NORMALIZATIONS:
        raise ValueError(f"unknown normalization {normalization!r}; choose from {', '.join(NORMALIZATIONS)}")
    lam = np.asarray(spectrum.eigenvalues, dtype=np.float64)
    z = spectrum.n_zero_modes
    if len(lam) <= z:
        raise ValueError(f"the spectrum has {len(lam)} eigenvalues, all of them among its {z} zero modes")
    if z and np.max(np.abs(lam[:z])) > ZERO_TOLERANCE * lam[z]:
        raise ValueError(
            f"expected {z} zero eigenvalue(s) ({spectrum.n_components} component(s), {spectrum.boundary}), "
            f"but the smallest are {lam[: z + 1].tolist()}; is the component count or boundary condition right?"
        )
    n = len(lam) - z if n is None else n
    if n < 1 or n > len(lam) - z:
        raise ValueError(f"cannot keep {n} values: the spectrum has {len(lam) - z} non-zero eigenvalues")
    if normalization == "spectral-area":
        from .invariants import heat_trace_invariants

        scale = heat_trace_invariants(spectrum).area.value
        values = lam[z : z + n] * scale
        if reweight:
            values = values / np.arange(1, n + 1)
    else:
        if normalization == "area" and (not np.isfinite(spectrum.measure) or spectrum.measure <= 0):
            raise ValueError("area normalization needs the spectrum's measure (area or volume)")
        rows, scales = normalized_rows(
            lam[None],
            np.array([z]),
            n,
            normalization=normalization,
            reweight=reweight,
            measure=np.array([spectrum.measure]),
            dim=np.array([spectrum.dim]),
        )
        values, scale = rows[0], float(scales[0])
    return Fingerprint(
        values=values,
        normalization=normalization,
        n=len(values),
        reweight=reweight,
        zeros_dropped=z,
        scale=float(scale),
        degree=spectrum.degree,
        n_dofs=spectrum.n_dofs,
        boundary=spectrum.boundary,
        dim=spectrum.dim,
        source=spectrum.source,
        source_hash=spectrum.source_hash,
        version=spectrum.version,
    )
