"""The eigenproblem: factorization backends, dense/Lanczos/LOBPCG solvers, completeness checks, Spectrum."""

from .backends import available_backends, count_eigenvalues_below, factorize
from .eigen import EigenOptions, smallest_eigenpairs
from .options import SolverOptions
from .spectrum import EigenResult, SolverInfo, Spectrum

__all__ = [
    "EigenOptions",
    "EigenResult",
    "SolverInfo",
    "SolverOptions",
    "Spectrum",
    "available_backends",
    "count_eigenvalues_below",
    "factorize",
    "smallest_eigenpairs",
]
