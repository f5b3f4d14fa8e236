"""Tetrahedral meshes of solids: immutable, validated, positively oriented."""

from __future__ import annotations

from functools import cached_property

import numpy as np

from ..errors import DegenerateMeshError, EmptyMeshError, MeshError
from . import topology

__all__ = ["TetMesh", "box_tet_mesh", "kuhn_grid"]


class TetMesh:
    """A tetrahedral mesh of a solid in R³.

    Parameters
    ----------
    points : (n, 3) array_like
    cells : (m, 4) array_like of int
    source : str, optional
    notes : tuple of str, optional

    Raises
    ------
    EmptyMeshError, MeshError
        Empty input, wrong shapes, non-finite points, indices out of range, a
        cell repeating a vertex.
    DegenerateMeshError
        Cells of (numerically) zero volume.

    Notes
    -----
    Cells with negative orientation are reordered (two vertices swapped):
    orientation does not change the spectrum, and the note says how many.
    """

    __slots__ = ("__dict__", "cells", "notes", "points", "source")

    def __init__(self, points, cells, *, source: str = "", notes: tuple[str, ...] = ()) -> None:
        pts = np.asarray(points, dtype=np.float64)
        tet = np.asarray(cells)
        if pts.size == 0 or tet.size == 0:
            raise EmptyMeshError(f"tetrahedral mesh {source} is empty ({len(pts)} points, {len(tet)} cells)")
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise MeshError(f"points must have shape (n, 3), got {pts.shape}")
        if tet.ndim != 2 or tet.shape[1] != 4 or not np.issubdtype(tet.dtype, np.integer):
            raise MeshError(f"cells must be an (m, 4) integer array, got {tet.shape} {tet.dtype}")
        if not np.isfinite(pts).all():
            raise MeshError("tetrahedral mesh has non-finite coordinates; fix or remove those vertices")
        tet = tet.astype(np.intp)
        if tet.min() < 0 or tet.max() >= len(pts):
            raise MeshError(f"cell vertex indices must lie in [0, {len(pts) - 1}]")
        if np.any(np.sort(tet, axis=1)[:, 1:] == np.sort(tet, axis=1)[:, :-1]):
            raise MeshError("a tetrahedron repeats a vertex; remove it")
        vol = self._signed_volumes(pts, tet)
        scale = np.max(np.abs(pts[tet] - pts[tet[:, :1]]), axis=(1, 2)) ** 3
        bad = np.flatnonzero(np.abs(vol) <= 1e-12 * scale)
        if len(bad):
            raise DegenerateMeshError(
                f"{len(bad)} of {len(tet)} tetrahedra have zero volume (first: {bad[0]})", cells=bad
            )
        neg = vol < 0
        notes = tuple(notes)
        if neg.any():
            tet = tet.copy()
            tet[neg, 0], tet[neg, 1] = tet[neg, 1], tet[neg, 0].copy()
            notes += (f"reoriented {int(neg.sum())} negatively oriented tetrahedra (the spectrum does not change)",)
        pts, tet = pts.copy(), tet.copy()
        pts.setflags(write=False)
        tet.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "cells", tet)
        object.__setattr__(self, "source", str(source))
        object.__setattr__(self, "notes", notes)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("TetMesh is immutable; build a new one")

    def __repr__(self) -> str:
        return f"TetMesh(n_points={len(self.points)}, n_cells={len(self.cells)})"

    @staticmethod
    def _signed_volumes(pts: np.ndarray, tet: np.ndarray) -> np.ndarray:
        p = pts[tet]
        return np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]) / 6.0

    @property
    def n_points(self) -> int:
        """Number of vertices."""
        return len(self.points)

    @property
    def n_cells(self) -> int:
        """Number of tetrahedra."""
        return len(self.cells)

    @property
    def volume(self) -> float:
        """Total volume."""
        return float(self._signed_volumes(self.points, self.cells).sum())

    @cached_property
    def boundary_faces(self) -> np.ndarray:
        """Triangles that belong to one tetrahedron only, ``(b, 3)``."""
        faces = topology.local_entities(self.cells, 3).reshape(-1, 3)
        uniq, inv = topology.entity_ids(faces)
        return uniq[np.bincount(inv, minlength=len(uniq)) == 1]

    @cached_property
    def n_components(self) -> int:
        """Number of connected components."""
        return topology.vertex_components(self.n_points, self.cells)[0]

    def transformed(self, matrix=None, offset=None) -> TetMesh:
        """Mesh with points ``x @ matrix.T + offset``."""
        pts = self.points if matrix is None else self.points @ np.asarray(matrix, float).T
        pts = pts if offset is None else pts + np.asarray(offset, float)
        return TetMesh(pts, self.cells, source=self.source, notes=self.notes)


def kuhn_grid(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tetrahedra of the tensor grid ``x × y × z``: 6 per grid cell (Kuhn/Freudenthal).

    Every cell is split along its diagonal from the corner nearest the
    origin, coordinate by coordinate (so, in the positive octant, the main
    diagonal).  Neighbouring cells agree on their shared faces, also across
    the coordinate planes, and the tetrahedra respect the planes
    ``|x_i| = |x_j|`` wherever all axes share the same sorted coordinates
    (the structure the mapped ball and cylinder need).  Each axis must
    contain 0 or lie on one side of it, so that no cell straddles a
    coordinate plane.

    Returns
    -------
    points : ((len(x)·len(y)·len(z)), 3) array
    cells : (6 · cells, 4) int array
    """
    axes = [np.asarray(a, dtype=np.float64) for a in (x, y, z)]
    for a in axes:
        if np.any(a[:-1] < 0) and np.any(a[1:] > 0) and not np.any(a == 0):
            raise MeshError("each grid axis must contain 0 or lie on one side of it")
    n = [len(a) for a in axes]
    g = np.meshgrid(*axes, indexing="ij")
    pts = np.column_stack([c.ravel() for c in g])
    lo = np.meshgrid(*(np.arange(k - 1) for k in n), indexing="ij")
    lo = [c.ravel() for c in lo]
    # per axis: start at the lower grid line unless the cell lies on the negative side
    start = [np.where(axes[d][lo[d] + 1] <= 0, lo[d] + 1, lo[d]) for d in range(3)]
    step = [np.where(axes[d][lo[d] + 1] <= 0, -1, 1) for d in range(3)]

    def vid(idx):
        return (idx[0] * n[1] + idx[1]) * n[2] + idx[2]

    tets = []
    for perm in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        cur = [c.copy() for c in start]
        path = [vid(cur)]
        for d in perm:
            cur[d] = cur[d] + step[d]
            path.append(vid(cur))
        tets.append(np.column_stack(path))
    return pts, np.vstack(tets)


def box_tet_mesh(a: float = 1.0, b: float = 1.0, c: float = 1.0, *, n: int = 4, source: str = "") -> TetMesh:
    """Structured mesh of ``[0,a]×[0,b]×[0,c]``: ``n`` divisions along the shortest side, 6 tets per cell.

    Every cell is split along its main diagonal (Kuhn/Freudenthal), which
    matches across neighbouring cells, so the mesh is conforming.
    """
    short = min(a, b, c)
    nx, ny, nz = (max(1, round(n * s / short)) for s in (a, b, c))
    pts, tets = kuhn_grid(np.linspace(0, a, nx + 1), np.linspace(0, b, ny + 1), np.linspace(0, c, nz + 1))
    return TetMesh(pts, tets, source=source or f"box:a={a},b={b},c={c},resolution={n}")
