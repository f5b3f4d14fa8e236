"""The Dirichlet condition on the discrete problem: which DOFs are free, and back to all DOFs."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .dofmap import DofMap

__all__ = ["CLOSED_DIRICHLET_NOTE", "dirichlet_free_dofs", "restricted", "with_boundary_zeros"]

#: Said when Dirichlet is asked for on a shape without a boundary.
CLOSED_DIRICHLET_NOTE = "closed surface: no boundary, so Dirichlet is the same problem as Neumann"


def dirichlet_free_dofs(dofmap: DofMap, bc: str, has_boundary: bool) -> np.ndarray | None:
    """The DOFs off the boundary for ``bc == "dirichlet"`` on a shape with one; ``None``: every DOF is free."""
    if bc != "dirichlet" or not has_boundary:
        return None
    return np.setdiff1d(np.arange(dofmap.n_dofs), dofmap.boundary_dofs)


def restricted(a: sp.sparray, b: sp.sparray, free: np.ndarray | None) -> tuple[sp.sparray, sp.sparray]:
    """``A`` and ``B`` on the free DOFs (the rows and columns of the boundary DOFs removed)."""
    if free is None:
        return a, b
    return a[free][:, free], b[free][:, free]


def with_boundary_zeros(vecs: np.ndarray, free: np.ndarray | None, n_dofs: int) -> np.ndarray:
    """Eigenvectors on all DOFs: the computed values on the free ones, zero on the Dirichlet boundary."""
    if free is None:
        return vecs
    full = np.zeros((n_dofs, vecs.shape[1]))
    full[free] = vecs
    return full
