"""A proof from outside the spectra: bounds of the ratio of two shapes' exact eigenvalues.

A verified cell-for-cell map between two meshes
(:class:`~shapedna.geometry.mesh.correspondence.MeshMap`) proves
``c_lo ≤ Λ_i(a)/Λ_i(b) ≤ c_hi`` for every exact eigenvalue (min–max through the
piecewise-affine map; no error estimate, no saturation assumption).
:meth:`RatioBound.log_interval` turns that into bounds of the log-fingerprint
differences ``δ_i = g_i^a − g_i^b`` for each normalization, which
:func:`~shapedna.fingerprint.decision.decide` intersects with the spectral ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..solve import Spectrum

__all__ = ["RatioBound"]


@dataclass(frozen=True)
class RatioBound:
    """``low ≤ Λ_i(a) / Λ_i(b) ≤ high`` for every exact eigenvalue, proven outside the spectra.

    A cell-for-cell map between the two meshes gives one
    (:class:`~shapedna.geometry.mesh.correspondence.MeshMap`: a moved, mirrored,
    scaled, renumbered or midpoint-subdivided copy has ``high/low − 1`` of about 1e-9).
    It needs no error estimate and no saturation assumption, so :func:`decide`
    intersects it with the spectra's bounds.
    """

    low: float
    high: float
    evidence: str = ""

    @classmethod
    def between(cls, a: object, b: object) -> RatioBound | None:
        """The bound a cell-for-cell map between the meshes ``a`` and ``b`` proves, or ``None`` (no map found).

        Either may be the finer (midpoint-subdivided) one; shapes that are not meshes have no map.
        """
        from ..geometry.mesh.correspondence import find_map

        n_a, n_b = getattr(a, "n_cells", None), getattr(b, "n_cells", None)
        if n_a is None or n_b is None:
            return None
        if n_a >= n_b:  # b's cells (subdivided, if fewer) onto a's: Λ(a)/Λ(b) within the map's ratio
            found = find_map(b, a)
            return None if found is None else cls(found.ratio_low, found.ratio_high, found.describe())
        found = find_map(a, b)  # a is the coarser: its map onto b bounds Λ(b)/Λ(a)
        return None if found is None else cls(1.0 / found.ratio_high, 1.0 / found.ratio_low, found.describe())

    def log_interval(self, normalization: str, n: int, a: Spectrum, b: Spectrum) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of ``δ_i = g_i^a − g_i^b`` for the normalized log-fingerprints (see the module docstring)."""
        r_lo, r_hi = math.log(self.low), math.log(self.high)
        if normalization in ("first", "slope"):  # the scale's ratio moves opposite to the eigenvalues'
            lo, hi = np.full(n, r_lo - r_hi), np.full(n, r_hi - r_lo)
            if normalization == "first":
                lo[0] = hi[0] = 0.0
            return lo, hi
        shift = (2.0 / a.dim) * (math.log(a.measure) - math.log(b.measure)) if normalization == "area" else 0.0
        return np.full(n, r_lo + shift), np.full(n, r_hi + shift)
