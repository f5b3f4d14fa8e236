"""Cracks between glued patches: boundary curves that coincide on the surface but share no vertices.

Patches of a parametric surface are glued where their nodes meet in space
(:func:`shapedna.fem.build_dofmap_by_position`).  When two patches meet along
a curve but are triangulated differently there (different divisions or
knot lines on the shared edge), their nodes do not meet: the finite element
space is cut along the curve and the spectrum is that of a surface with a
slit — quietly wrong.  :func:`find_cracks` finds such curves: it samples the
boundary edges left after gluing on the exact surface and reports pairs of
edges, not sharing a vertex, that come closer than a fraction of their length.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...errors import NonConformingError
from .maps import ParametricPatch

__all__ = ["check_conforming", "find_cracks"]


def find_cracks(patches: Sequence[ParametricPatch], *, samples: int = 8, ratio: float = 0.1) -> np.ndarray:
    """Surface points where two boundary edges that share no vertex run within ``ratio`` × their length.

    Parameters
    ----------
    patches : sequence of ParametricPatch
        The patches of a parametric surface.
    samples : int
        Points evaluated on the surface along every boundary edge.
    ratio : float
        Closeness, relative to the shorter edge, below which two boundary
        edges count as lying on one curve.

    Returns
    -------
    (n, 3) array
        One point per boundary edge on a crack (empty for a conforming surface).
    """
    from scipy.spatial import cKDTree

    from ..mesh.topology import coincident_labels, entity_ids

    offsets = np.cumsum([0] + [len(p.uv) for p in patches])
    vert = np.vstack([p.surface.evaluate(p.uv)[0] for p in patches])  # evaluated once: gluing and edge end points
    labels = coincident_labels(vert)
    # every triangle edge as (global parameter vertex a, b, patch); its glued label pair identifies it
    ends, patch_of = [], []
    for i, (p, o) in enumerate(zip(patches, offsets, strict=False)):
        c = p.cells + o
        e = np.vstack([c[:, [0, 1]], c[:, [1, 2]], c[:, [2, 0]]])
        ends.append(e)
        patch_of.append(np.full(len(e), i))
    ends, patch_of = np.vstack(ends), np.concatenate(patch_of)
    lab = np.sort(labels[ends], axis=1)
    _, inv = entity_ids(lab)
    boundary = (np.bincount(inv)[inv] == 1) & (lab[:, 0] != lab[:, 1])
    if not boundary.any():
        return np.zeros((0, 3))
    ends, patch_of, lab = ends[boundary], patch_of[boundary], lab[boundary]
    uv_all = np.vstack([p.uv for p in patches])
    t = (np.arange(samples) + 0.5) / samples
    pts = np.empty((len(ends), samples, 3))
    for i, p in enumerate(patches):
        sel = np.flatnonzero(patch_of == i)
        if len(sel) == 0:
            continue
        a, b = uv_all[ends[sel, 0]], uv_all[ends[sel, 1]]
        q = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
        pts[sel] = p.surface.evaluate(q.reshape(-1, 2))[0].reshape(len(sel), samples, 3)
    # edge length on the surface, from its samples and end points
    chain = np.concatenate([vert[ends[:, :1]], pts, vert[ends[:, 1:]]], axis=1)
    length = np.linalg.norm(np.diff(chain, axis=1), axis=2).sum(axis=1)
    flat = pts.reshape(-1, 3)
    owner = np.repeat(np.arange(len(ends)), samples)
    tree = cKDTree(flat)
    radius = ratio * length.min()
    pairs = tree.query_pairs(r=radius, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 3))
    e1, e2 = owner[pairs[:, 0]], owner[pairs[:, 1]]
    shares = (lab[e1, :, None] == lab[e2, None, :]).any(axis=(1, 2))
    close = (~shares) & (
        np.linalg.norm(flat[pairs[:, 0]] - flat[pairs[:, 1]], axis=1) < ratio * np.minimum(length[e1], length[e2])
    )
    bad = np.unique(np.concatenate([e1[close], e2[close]]))
    return pts[bad, samples // 2]


def check_conforming(patches: Sequence[ParametricPatch], *, source: str = "") -> None:
    """Raise :class:`~shapedna.errors.NonConformingError` if ``patches`` (of the surface ``source``) meet along cracks.

    A single patch is checked too (a periodic seam triangulated differently on its two sides is a crack).
    """
    cracks = find_cracks(patches)
    if len(cracks):
        lo, hi = cracks.min(axis=0), cracks.max(axis=0)
        raise NonConformingError(
            f"{source or 'the surface'}: {len(cracks)} boundary edges lie on curves where patches meet "
            f"without sharing vertices (a crack, between {np.round(lo, 4).tolist()} and {np.round(hi, 4).tolist()}); "
            "the spectrum would be that of a slit surface. Triangulate the patches compatibly along shared "
            "edges (the same divisions / knot lines on both sides), or mesh the model as one triangle mesh",
            cracks,
        )
