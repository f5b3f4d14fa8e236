"""The eigensolver's failure: not every requested eigenpair converged (what did converge comes along)."""

from __future__ import annotations

from typing import Any

from ..errors import ShapeDNAError

__all__ = ["EigenNoConvergence", "converged_prefix"]


def converged_prefix(good: Any) -> int:
    """How many of the ascending eigenpairs, whose convergence is ``good``, converged before the first that did not."""
    import numpy as np

    good = np.asarray(good, dtype=bool)
    return len(good) if good.all() else int(np.argmin(good))


class EigenNoConvergence(ShapeDNAError, RuntimeError):
    """The eigensolver did not deliver all requested eigenpairs.

    Attributes
    ----------
    eigenvalues : numpy.ndarray
        The lowest eigenvalues, ascending, up to the first that did not converge (possibly none): a
        converged one above an unconverged one is left out, so that these are the first ``len``
        of the spectrum as far as the iteration found it.
    eigenvectors : numpy.ndarray or None
        Their eigenvectors, if they were requested.
    """

    def __init__(self, message: str, eigenvalues: Any = None, eigenvectors: Any = None) -> None:
        super().__init__(message)
        self.eigenvalues = eigenvalues
        self.eigenvectors = eigenvectors
