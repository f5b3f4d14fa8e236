"""Fingerprints: normalized, truncated spectra, their distances, error budgets and embedding (MDS).

The names below are imported on first use (PEP 562): a command line that only needs the normalizations'
names or one function does not load the error budgets, the decision rule and the invariants' fits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_getattr

# eager: the function ``distance`` shares its name with its module, which would shadow it once imported
from .distance import DEFAULT_DISTANCE, DISTANCES, distance, distance_matrix

if TYPE_CHECKING:
    from .bounds import DEFAULT_NORMALIZATION
    from .budget import (
        ROUNDOFF,
        SAFETY,
        Verification,
        fingerprint_budget,
        verify,
    )
    from .comparison import Comparison, compare_spectra
    from .decision import (
        MIN_VALUES,
        PRESERVED_TOLERANCE,
        SAME_SHAPE_TOLERANCE,
        Decision,
        RatioBound,
        compared_length,
        decide,
    )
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

#: Each public name and the module that defines it.
_LAZY = {
    "ROUNDOFF": "budget",
    "SAFETY": "budget",
    "Verification": "budget",
    "fingerprint_budget": "budget",
    "verify": "budget",
    "Comparison": "comparison",
    "compare_spectra": "comparison",
    "DEFAULT_NORMALIZATION": "bounds",
    "MIN_VALUES": "decision",
    "PRESERVED_TOLERANCE": "decision",
    "SAME_SHAPE_TOLERANCE": "decision",
    "Decision": "decision",
    "RatioBound": "decision",
    "compared_length": "decision",
    "decide": "decision",
    "Estimate": "invariants",
    "SolidInvariants": "invariants",
    "SurfaceInvariants": "invariants",
    "discrete_constant_term": "invariants",
    "heat_trace_invariants": "invariants",
    "solid_heat_trace_invariants": "invariants",
    "weyl_area": "invariants",
    "classical_mds": "mds",
    "Fingerprint": "model",
    "NORMALIZATIONS": "normalize",
    "fingerprint": "normalize",
    "normalized_rows": "normalize",
    "REFINE_DOF_LIMIT": "refinement",
    "refinement_steps": "refinement",
}


__getattr__ = lazy_getattr(__name__, _LAZY, globals())


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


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
