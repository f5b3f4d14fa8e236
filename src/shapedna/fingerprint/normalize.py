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

Zero eigenvalues are dropped by count, not by threshold: one per connected
component for Neumann conditions and closed surfaces, none for Dirichlet on a
surface with boundary.  The dropped values are checked to be zero relative to
the first kept one, and a mismatch is an error (it means the component count
or the boundary condition is not what the spectrum says).
"""

from __future__ import annotations

import numpy as np

from ..solve import Spectrum
from .model import Fingerprint

__all__ = ["NORMALIZATIONS", "fingerprint", "zero_mode_count"]

NORMALIZATIONS = ("first", "slope", "area", "spectral-area", "none")


def zero_mode_count(spectrum: Spectrum) -> int:
    """Number of zero eigenvalues the problem has: components for Neumann/closed, 0 for Dirichlet with boundary."""
    if spectrum.boundary == "dirichlet" and spectrum.has_boundary:
        return 0
    return int(spectrum.n_components)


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
    z = zero_mode_count(spectrum)
    if len(lam) <= z:
        raise ValueError(f"the spectrum has {len(lam)} eigenvalues, all of them among its {z} zero modes")
    kept = lam[z:]
    if z and np.max(np.abs(lam[:z])) > 1e-6 * kept[0]:
        raise ValueError(
            f"expected {z} zero eigenvalue(s) ({spectrum.n_components} component(s), {spectrum.boundary}), "
            f"but the smallest are {lam[: z + 1].tolist()}; is the component count or boundary condition right?"
        )
    if n is not None:
        if n < 1 or n > len(kept):
            raise ValueError(f"cannot keep {n} values: the spectrum has {len(kept)} non-zero eigenvalues")
        kept = kept[:n]
    if normalization == "first":
        scale = 1.0 / kept[0]
    elif normalization == "slope":
        i = np.arange(1, len(kept) + 1, dtype=np.float64)
        scale = float(i @ i / (i @ kept))
    elif normalization == "area":
        if not np.isfinite(spectrum.measure) or spectrum.measure <= 0:
            raise ValueError("area normalization needs the spectrum's measure (area or volume)")
        scale = float(spectrum.measure) ** (2.0 / spectrum.dim)
    elif normalization == "spectral-area":
        from .invariants import heat_trace_invariants

        scale = heat_trace_invariants(spectrum).area.value
    else:
        scale = 1.0
    values = kept * scale
    if reweight:
        values = values / np.arange(1, len(values) + 1)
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
