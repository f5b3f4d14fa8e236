"""The eigensolver's failure: not every requested eigenpair converged (what did converge comes along)."""

from __future__ import annotations

from typing import Any

from ..errors import ShapeDNAError

__all__ = ["EigenNoConvergence"]


class EigenNoConvergence(ShapeDNAError, RuntimeError):
    """The eigensolver did not deliver all requested eigenpairs.

    Attributes
    ----------
    eigenvalues : numpy.ndarray
        The eigenvalues that did converge (ascending), possibly empty.
    eigenvectors : numpy.ndarray or None
        Their eigenvectors, if they were requested.
    """

    def __init__(self, message: str, eigenvalues: Any = None, eigenvectors: Any = None) -> None:
        super().__init__(message)
        self.eigenvalues = eigenvalues
        self.eigenvectors = eigenvectors
