"""Shapes of several connected components: one eigenproblem per component, merged.

``A`` and ``B`` of a shape with N components are block-diagonal (after a permutation):
the spectrum is the union of the components' spectra.  Solved as one problem, a
block Lanczos method holds a multiplicity only up to its block size — and a
multi-component shape has many: the zero eigenvalue N times (Neumann, closed
components), and every eigenvalue N times when the components are alike (N spheres:
``l(l+1)`` ``N(2l+1)`` times).  Solved per component, no multiplicity is shared
between solves but that of a component itself, which its own solve and check
hold as for any shape.  Components whose matrices are equal (the same entries in
the same order: copies of one part) are solved once.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from .spectrum import EigenResult

__all__ = ["dof_components", "smallest_eigenpairs_by_component"]


def dof_components(a: sp.sparray) -> tuple[int, np.ndarray]:
    """Connected components of the sparsity graph of ``a``: their number and the label of every DOF."""
    from scipy.sparse.csgraph import connected_components  # only for shapes of several components

    return connected_components(sp.csr_array(a), directed=False)


def _key(a: sp.csr_array, b: sp.csr_array) -> str:
    """A digest of a block's matrices: equal blocks are solved once."""
    h = hashlib.sha256()
    for m in (a, b):
        m = sp.csr_array(m)
        m.sort_indices()
        for arr in (m.indptr, m.indices, m.data):
            h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def smallest_eigenpairs_by_component(
    a: sp.sparray,
    b: sp.sparray,
    k: int,
    solve: Callable[..., EigenResult],
    *,
    vectors: bool = False,
    labels: tuple[int, np.ndarray] | None = None,
) -> EigenResult:
    """The ``k`` smallest eigenpairs of ``A u = λ B u`` from one solve per connected component of ``A``.

    Parameters
    ----------
    a, b : sparse (n, n)
    k : int
    solve : callable
        ``solve(a, b, k, vectors=...)`` → :class:`EigenResult`, for one component
        (:func:`shapedna.solve.smallest_eigenpairs` with its options bound).
    vectors : bool
        Also return the eigenvectors (zero outside their component).
    labels : (n_components, labels), optional
        :func:`dof_components` of ``a``, if already known.

    Returns
    -------
    EigenResult
        The ``k`` smallest of all components' eigenvalues, ascending (ties by
        component order); the solver info of the largest component, with the
        solves and timings summed and ``n_computed`` the total.
    """
    n_comp, lab = labels if labels is not None else dof_components(a)
    a, b = sp.csr_array(a), sp.csr_array(b)
    order = np.argsort(lab, kind="stable")
    starts = np.searchsorted(lab[order], np.arange(n_comp + 1))
    done: dict[str, EigenResult] = {}
    values, owners, results, blocks = [], [], [], []
    for c in range(n_comp):
        idx = order[starts[c] : starts[c + 1]]
        sa, sb = a[idx][:, idx], b[idx][:, idx]
        key = _key(sa, sb)
        if key not in done:
            done[key] = solve(sa, sb, min(k, len(idx)), vectors=vectors)
        res = done[key]
        values.append(res.eigenvalues)
        owners.append(np.full(len(res.eigenvalues), c))
        results.append(res)
        blocks.append(idx)
    lam, owner = np.concatenate(values), np.concatenate(owners)
    position = np.concatenate([np.arange(len(v)) for v in values])
    pick = np.lexsort((position, owner, lam))[:k]
    vecs = None
    if vectors:
        vecs = np.zeros((a.shape[0], len(pick)))
        for j, p in enumerate(pick):
            c = owner[p]
            vecs[blocks[c], j] = results[c].eigenvectors[:, position[p]]
    largest = max(range(n_comp), key=lambda c: len(blocks[c]))
    infos = [r.info for r in done.values()]
    timings: dict[str, float] = {}
    for info in infos:
        for name, t in info.timings.items():
            timings[name] = timings.get(name, 0.0) + t
    info = replace(
        results[largest].info,
        n_requested=k,
        n_computed=int(sum(len(v) for v in values)),
        n_solves=int(sum(i.n_solves for i in infos)),
        max_residual=float(max(i.max_residual for i in infos)),
        timings=timings,
    )
    return EigenResult(lam[pick], vecs, info)
