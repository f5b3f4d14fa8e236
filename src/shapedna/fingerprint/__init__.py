"""Fingerprints: normalized, truncated spectra, their distances and their embedding (MDS)."""

from .distance import DISTANCES, distance, distance_matrix
from .mds import classical_mds
from .model import Fingerprint
from .normalize import NORMALIZATIONS, fingerprint, zero_mode_count

__all__ = [
    "DISTANCES",
    "NORMALIZATIONS",
    "Fingerprint",
    "classical_mds",
    "distance",
    "distance_matrix",
    "fingerprint",
    "zero_mode_count",
]
