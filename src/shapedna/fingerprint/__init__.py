"""Fingerprints: normalized, truncated spectra, their distances, error budgets and embedding (MDS)."""

from .budget import (
    ROUNDOFF,
    SAFETY,
    Verification,
    fingerprint_budget,
    verify,
)
from .comparison import Comparison, compare_spectra
from .decision import (
    DEFAULT_NORMALIZATION,
    MIN_VALUES,
    PRESERVED_TOLERANCE,
    SAME_SHAPE_TOLERANCE,
    Decision,
    RatioBound,
    compared_length,
    decide,
)
from .distance import DEFAULT_DISTANCE, DISTANCES, distance, distance_matrix
from .invariants import (
    Estimate,
    SolidInvariants,
    SurfaceInvariants,
    discrete_constant_term,
    heat_trace_invariants,
    solid_heat_trace_invariants,
    weyl_area,
)
from .mds import classical_mds
from .model import Fingerprint
from .normalize import NORMALIZATIONS, fingerprint, normalized_rows
from .refinement import REFINE_DOF_LIMIT, refinement_steps

__all__ = [
    "DEFAULT_DISTANCE",
    "DEFAULT_NORMALIZATION",
    "DISTANCES",
    "MIN_VALUES",
    "NORMALIZATIONS",
    "PRESERVED_TOLERANCE",
    "REFINE_DOF_LIMIT",
    "ROUNDOFF",
    "SAFETY",
    "SAME_SHAPE_TOLERANCE",
    "Comparison",
    "Decision",
    "Estimate",
    "Fingerprint",
    "RatioBound",
    "SolidInvariants",
    "SurfaceInvariants",
    "Verification",
    "classical_mds",
    "compare_spectra",
    "compared_length",
    "decide",
    "discrete_constant_term",
    "distance",
    "distance_matrix",
    "fingerprint",
    "fingerprint_budget",
    "heat_trace_invariants",
    "normalized_rows",
    "refinement_steps",
    "solid_heat_trace_invariants",
    "verify",
    "weyl_area",
]
