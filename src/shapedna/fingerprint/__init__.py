"""Fingerprints: normalized, truncated spectra, their distances and their embedding (MDS)."""

from .distance import DISTANCES, distance, distance_matrix
from .invariants import (
    Estimate,
    SolidInvariants,
    SurfaceInvariants,
    heat_trace_invariants,
    solid_heat_trace_invariants,
    weyl_area,
)
from .mds import classical_mds
from .model import Fingerprint
from .normalize import NORMALIZATIONS, fingerprint, normalized_rows

__all__ = [
    "DISTANCES",
    "NORMALIZATIONS",
    "Estimate",
    "Fingerprint",
    "SolidInvariants",
    "SurfaceInvariants",
    "classical_mds",
    "distance",
    "distance_matrix",
    "fingerprint",
    "heat_trace_invariants",
    "normalized_rows",
    "solid_heat_trace_invariants",
    "weyl_area",
]
