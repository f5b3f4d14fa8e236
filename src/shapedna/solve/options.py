"""How to solve: one :class:`SolverOptions` from the edge to the eigensolver."""

from __future__ import annotations

from dataclasses import dataclass

from .backends import BACKENDS
from .eigen import CHECKS, METHODS, check_solver_options
from .memory import parse_memory_limit

__all__ = ["BACKEND_CHOICES", "CHECKS", "METHODS", "SolverOptions"]

#: ``backend=`` values: ``"auto"`` (the fastest installed) or one of :data:`~shapedna.solve.backends.BACKENDS`.
BACKEND_CHOICES = ("auto", *BACKENDS)


@dataclass(frozen=True)
class SolverOptions:
    """How ``compute_spectrum`` solves ``A u = λ B u`` (``compute_spectrum(solver=...)``, the CLI's solver options).

    Attributes
    ----------
    method : {"auto", "block", "arpack", "lobpcg"}
        Eigensolver (see :func:`~shapedna.solve.smallest_eigenpairs`).
    backend : {"auto", "cholmod", "cholmod-wheel", "cholespy", "superlu"}
        Sparse factorization; ``"auto"`` is the fastest installed.
    check : {"auto", "deflation", "inertia", "none"}
        Completeness check of the computed eigenvalues.
    seed : int
        Seed of the starting vectors (results are reproducible for a given seed).
    memory_limit : float, str or None
        Bytes the computation may use (``"8G"``; ``"inf"``: no check); default the cgroup limit or the
        available memory.
    """

    method: str = "auto"
    backend: str = "auto"
    check: str = "auto"
    seed: int = 0
    memory_limit: float | str | None = None

    def __post_init__(self) -> None:
        check_solver_options(method=self.method, check=self.check, backend=self.backend)
        parse_memory_limit(self.memory_limit)
