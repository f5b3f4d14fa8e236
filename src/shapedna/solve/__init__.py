"""The eigenproblem: factorization backends, shift-invert Lanczos with completeness checks, Spectrum."""

from .backends import available_backends, count_eigenvalues_below, factorize
from .eigen import EigenResult, SolverInfo, smallest_eigenpairs
from .spectrum import Spectrum

__all__ = [
    "EigenResult",
    "SolverInfo",
    "Spectrum",
    "available_backends",
    "count_eigenvalues_below",
    "factorize",
    "smallest_eigenpairs",
]
