"""Marching tetrahedra: a closed, manifold triangle mesh of ``{F = 0}`` from its values on a grid.

Every grid cube is cut into the six tetrahedra around its main diagonal (the
same cut in every cube, so neighbouring cubes share their faces' cuts); in
each tetrahedron whose corners change sign the zero set is one triangle or
two.  A mesh vertex sits on each grid edge that changes sign (linear
interpolation), shared by every tetrahedron around that edge — so the mesh
is manifold and closed wherever the surface stays inside the grid.  Its
triangles can be arbitrarily thin; :mod:`.relax` makes them good.
"""

from __future__ import annotations

from itertools import permutations

import numpy as np

from ...errors import EmptyMeshError, MeshError
from .functions import ImplicitFunction

__all__ = ["marching_tetrahedra"]

#: The six tetrahedra of the unit cube around its diagonal, as corner bits (x = 1, y = 2, z = 4).
_KUHN = np.array([[0, *np.cumsum([1 << a for a in perm])] for perm in permutations(range(3))])


def marching_tetrahedra(
    function: ImplicitFunction, lo: np.ndarray, hi: np.ndarray, spacing: float
) -> tuple[np.ndarray, np.ndarray]:
    """Points ``(n, 3)`` and triangles ``(m, 3)`` of the zero set of ``function`` in the box ``[lo, hi]``.

    Raises
    ------
    EmptyMeshError
        The zero set does not meet the box.
    MeshError
        It leaves the box (the mesh would have a boundary there).
    """
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    n = np.maximum(2, np.ceil((hi - lo) / spacing).astype(int))
    axes = [np.linspace(lo[i], hi[i], n[i] + 1) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    values = function.value(grid)
    faces = np.concatenate([values.reshape(n + 1)[s].ravel() for s in _box_faces()])
    if np.any(faces <= 0):
        raise MeshError(f"the surface {function.name} leaves the meshing box [{lo}, {hi}]; enlarge the box")
    inside = values < 0  # zero counts as outside: every sign change is strict
    stride = np.array([(n[1] + 1) * (n[2] + 1), n[2] + 1, 1])
    origin = (np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1).reshape(-1, 3) @ stride).ravel()
    corner = np.array([((c >> np.arange(3)) & 1) @ stride for c in range(8)])
    edges = []
    for tet in _KUHN:
        t = origin[:, None] + corner[tet][None]
        neg = inside[t]
        count = neg.sum(1)
        keep = (count > 0) & (count < 4)
        t, neg, count = t[keep], neg[keep], count[keep]
        flip = count == 3
        neg[flip] = ~neg[flip]  # the minority first: one or two corners
        t = np.take_along_axis(t, np.argsort(~neg, axis=1, kind="stable"), 1)
        one, two = t[neg.sum(1) == 1], t[neg.sum(1) == 2]
        edges.append(np.stack([np.stack([one[:, 0], one[:, k]], -1) for k in (1, 2, 3)], 1))
        quad = [np.stack([two[:, i], two[:, j]], -1) for i, j in ((0, 2), (0, 3), (1, 3), (1, 2))]
        edges.append(np.stack([quad[0], quad[1], quad[2]], 1))
        edges.append(np.stack([quad[0], quad[2], quad[3]], 1))
    crossing = np.sort(np.concatenate(edges), axis=2)  # (m, 3, 2) grid edges of each triangle's corners
    if not len(crossing):
        raise EmptyMeshError(f"the surface {function.name} does not meet the meshing box [{lo}, {hi}]")
    key = crossing[..., 0].astype(np.int64) * len(values) + crossing[..., 1]
    unique, triangles = np.unique(key.ravel(), return_inverse=True)
    a, b = unique // len(values), unique % len(values)
    s = values[a] / (values[a] - values[b])
    points = grid[a] + s[:, None] * (grid[b] - grid[a])
    return points, triangles.reshape(-1, 3)


def _box_faces() -> list[tuple[slice | int, ...]]:
    """Index expressions of the six faces of a 3-D grid array."""
    full = slice(None)
    return [tuple(end if axis == k else full for axis in range(3)) for k in range(3) for end in (0, -1)]
