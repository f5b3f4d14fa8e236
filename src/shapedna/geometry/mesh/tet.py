"""Tetrahedral meshes of solids: immutable, validated, positively oriented."""

from __future__ import annotations

from functools import cached_property

import numpy as np

from ...errors import DegenerateMeshError, DuplicateCellError, EmptyMeshError, MeshError
from ..shape import CellGeometry, Shape, mesh_hash
from . import quality, topology

__all__ = ["TetMesh"]


class TetMesh(Shape):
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
        Empty input, wrong shapes, complex or non-finite points, indices out of
        range, a size outside :data:`~.quality.SIZE_RANGE`.
    DegenerateMeshError
        Cells of (numerically) zero volume, including those that repeat a vertex.

    Notes
    -----
    Cells with negative orientation are reordered (two vertices swapped):
    orientation does not change the spectrum, and the note says how many.
    """

    __slots__ = ("__dict__", "cells", "notes", "points", "source")
    dim = 3

    def __init__(
        self, points, cells, *, source: str = "", notes: tuple[str, ...] = (), polyhedral: bool = True
    ) -> None:
        quality.check_coordinates(points, source=source)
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
        quality.check_size(pts[np.unique(tet)], source=source)
        vol = self._signed_volumes(pts, tet)
        scale = np.max(np.abs(pts[tet] - pts[tet[:, :1]]), axis=(1, 2)) ** 3
        bad = np.abs(vol) <= 1e-12 * scale  # a repeated vertex gives zero volume too
        bad |= quality.relative_size_too_small(pts, tet, 6.0 * np.abs(vol))
        if bad.any():
            idx = np.flatnonzero(bad)
            shown = ", ".join(str(i) for i in idx[:5]) + (", ..." if len(idx) > 5 else "")
            where = f" in {source}" if source else ""
            srt = np.sort(tet[idx], axis=1)
            n_rep = int(np.count_nonzero(np.any(srt[:, 1:] == srt[:, :-1], axis=1)))
            rep = f"; {n_rep} repeat{'s' if n_rep == 1 else ''} a vertex" if n_rep else ""
            raise DegenerateMeshError(
                f"{len(idx)} of {len(tet)} tetrahedra{where} have zero volume (tetrahedra {shown}{rep}); "
                "fix the mesh (re-mesh the solid, e.g. with TetGen or gmsh)",
                cells=idx,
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
        object.__setattr__(self, "polyhedral", bool(polyhedral))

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
        return topology.boundary_facets(self.cells)

    @cached_property
    def n_components(self) -> int:
        """Number of connected components."""
        return topology.vertex_components(self.n_points, self.cells)[0]

    @property
    def has_boundary(self) -> bool:
        """Whether some face belongs to one tetrahedron only (always, for a finite mesh)."""
        return len(self.boundary_faces) > 0

    def validate(self, *, allow_nonmanifold: bool = False) -> tuple[str, ...]:
        """A tetrahedron listed twice is an error (its volume would count twice)."""
        dup = quality.duplicate_cells(self.cells)
        if len(dup):
            where = f" in {self.source}" if self.source else ""
            raise DuplicateCellError(
                f"{len(dup)} tetrahedra{where} repeat another tetrahedron's vertices (first: tetrahedron "
                f"{dup[0, 0]} = tetrahedron {dup[0, 1]}), which would count their volume twice; delete the copies",
                cells=dup,
            )
        return ()

    def content_hash(self) -> str:
        """SHA-256 of the points and tetrahedra."""
        return mesh_hash(self.points, self.cells)

    def cell_geometry(self) -> CellGeometry:
        """Straight tetrahedra glued by their vertex numbers."""
        return CellGeometry(self.cells, self.n_points, points=self.points)

    def stacked_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """The points and tetrahedra."""
        return self.points, self.cells

    def transformed(self, matrix=None, offset=None) -> TetMesh:
        """Mesh with points ``x @ matrix.T + offset``."""
        pts = self.points if matrix is None else self.points @ np.asarray(matrix, float).T
        pts = pts if offset is None else pts + np.asarray(offset, float)
        return TetMesh(pts, self.cells, source=self.source, notes=self.notes)
