"""Triangle meshes of surfaces in R³: immutable, validated, with topology queries."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...errors import DegenerateMeshError, DuplicateCellError, EmptyMeshError, MeshError
from ..shape import CellGeometry, Rebuild, Shape, mesh_hash, rebuilt_finer
from . import quality, topology
from .cones import cone_sum
from .weld import WELD_NOTE_PREFIX

__all__ = ["DEGENERACY_TOLERANCE", "REPAIRS", "RepairReport", "TriangleMesh", "remove_degenerate_triangles"]

#: Midpoint subdivisions :meth:`TriangleMesh.refinements` tries at most (×4⁴ triangles).
MAX_SUBDIVISIONS = 4

logger = logging.getLogger(__name__)

#: A triangle is degenerate when ``2 * area / longest_edge**2`` (the sine of
#: its largest angle times the ratio of the other two edges, ≈ the sine of the
#: smallest angle) is below this value.  Such triangles make the stiffness
#: matrix singular or meaningless: the assembly's Gram determinant
#: ``|a|²|b|² − (a·b)²`` is rounded to about ``ε|a|²|b|²``, so below ~1e-8 it
#: has no correct digit (slivers of 4e-9 on a 40×40 grid fail there as "singular map").
DEGENERACY_TOLERANCE = 1e-8


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


class TriangleMesh(Shape):
    """A triangulated surface in R³ (or a planar domain embedded with z = 0).

    Parameters
    ----------
    points : (n, 3) or (n, 2) array_like
        Vertex coordinates; 2-D points get z = 0.
    cells : (m, 3) array_like of int
        Vertex indices of each triangle.
    source : str, optional
        Where the mesh came from (a path or a shape spec); kept as provenance.
    notes : tuple of str, optional
        What was done to the data on the way in (e.g. polygons triangulated).
    allow_degenerate : bool, default False
        Accept triangles of (numerically) zero area.  Topology queries work on
        such meshes, but spectra cannot be computed from them; see
        :func:`remove_degenerate_triangles`.

    Raises
    ------
    EmptyMeshError
        No points or no triangles.
    MeshError
        Wrong array shapes, complex or non-finite coordinates, indices out of
        range, a size outside :data:`~.quality.SIZE_RANGE`.
    DegenerateMeshError
        Triangles of zero area, including those that repeat a vertex (unless ``allow_degenerate``).

    Notes
    -----
    Arrays are copied and made read-only; a mesh never changes after
    construction.  Vertices no triangle uses are allowed and carry no degree
    of freedom.
    """

    __slots__ = ("__dict__", "cells", "notes", "points", "source")
    dim = 2

    def __init__(
        self,
        points: np.ndarray,
        cells: np.ndarray,
        *,
        source: str = "",
        notes: tuple[str, ...] = (),
        allow_degenerate: bool = False,
        polyhedral: bool = True,
        corner_term: bool = False,
    ) -> None:
        quality.check_coordinates(points, source=source)
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise MeshError(f"points must have shape (n, 3) (or (n, 2)), got {pts.shape}")
        if pts.shape[1] == 2:
            pts = np.column_stack([pts, np.zeros(len(pts))])
        tri = np.asarray(cells)
        if tri.size == 0 or len(pts) == 0:
            raise EmptyMeshError(
                f"mesh {source or ''} is empty ({len(pts)} points, {len(tri)} triangles); "
                "a spectrum needs at least one triangle".replace("  ", " ")
            )
        if tri.ndim != 2 or tri.shape[1] != 3:
            raise MeshError(f"cells must have shape (m, 3), got {tri.shape}")
        if not np.issubdtype(tri.dtype, np.integer):
            if not np.all(np.mod(tri, 1) == 0):
                raise MeshError("cells must contain integer vertex indices")
        tri = tri.astype(np.intp)
        bad = ~np.isfinite(pts).all(axis=1)
        if bad.any():
            idx = np.flatnonzero(bad)
            raise MeshError(
                f"{len(idx)} vertices have non-finite coordinates (NaN or inf), first at index "
                f"{idx[0]}: {pts[idx[0]].tolist()}; fix or remove them before computing a spectrum"
            )
        if tri.min() < 0 or tri.max() >= len(pts):
            raise MeshError(
                f"triangle vertex indices must lie in [0, {len(pts) - 1}], found range [{tri.min()}, {tri.max()}]"
            )
        object.__setattr__(self, "points", _frozen(pts))
        object.__setattr__(self, "cells", _frozen(tri))
        object.__setattr__(self, "source", str(source))
        object.__setattr__(self, "notes", tuple(notes))
        object.__setattr__(self, "polyhedral", bool(polyhedral))
        object.__setattr__(self, "corner_term", bool(corner_term))
        quality.check_size(self.points[self.used_vertices], source=self.source)
        if not allow_degenerate:
            self.check_degenerate()

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("TriangleMesh is immutable; build a new one")

    def __repr__(self) -> str:
        src = f", source={self.source!r}" if self.source else ""
        return f"TriangleMesh(n_points={self.n_points}, n_cells={self.n_cells}{src})"

    # -- sizes -------------------------------------------------------------
    @property
    def n_points(self) -> int:
        """Number of vertices (including unused ones)."""
        return len(self.points)

    @property
    def n_cells(self) -> int:
        """Number of triangles."""
        return len(self.cells)

    @cached_property
    def used_vertices(self) -> np.ndarray:
        """Sorted indices of the vertices that some triangle uses."""
        return np.flatnonzero(np.bincount(self.cells.ravel(), minlength=self.n_points))

    # -- geometry ----------------------------------------------------------
    @cached_property
    def triangle_areas(self) -> np.ndarray:
        """Area of each triangle, shape ``(m,)``."""
        p = self.points[self.cells]
        return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)

    @property
    def area(self) -> float:
        """Total surface area."""
        return float(self.triangle_areas.sum())

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """Length of each edge in :attr:`edges` order."""
        e = self.edges
        return np.linalg.norm(self.points[e[:, 1]] - self.points[e[:, 0]], axis=1)

    @property
    def mean_edge_length(self) -> float:
        """Mean edge length (the mesh size h)."""
        return float(self.edge_lengths.mean())

    def degenerate_triangles(self, tolerance: float = DEGENERACY_TOLERANCE) -> np.ndarray:
        """Triangles of zero area: ``2·area / longest_edge² < tolerance``, a repeated vertex, or tiny against the rest.

        See :func:`~.quality.degenerate_triangles`.
        """
        return quality.degenerate_triangles(self.points, self.cells, tolerance)

    def check_degenerate(self, tolerance: float = DEGENERACY_TOLERANCE) -> None:
        """Raise :class:`DegenerateMeshError` if any triangle has (numerically) zero area."""
        bad = self.degenerate_triangles(tolerance)
        if len(bad):
            shown = ", ".join(str(i) for i in bad[:5]) + (", ..." if len(bad) > 5 else "")
            where = f" in {self.source}" if self.source else ""
            tri = self.cells[bad]
            n_rep = int(
                np.count_nonzero((tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 0] == tri[:, 2]))
            )
            rep = f"; {n_rep} repeat{'s' if n_rep == 1 else ''} a vertex" if n_rep else ""
            raise DegenerateMeshError(
                f"{len(bad)} of {self.n_cells} triangles{where} have zero area (triangles {shown}{rep}); "
                "drop them with --repair drop-degenerate (Python: repair='drop-degenerate') or fix the mesh",
                cells=bad,
            )

    # -- topology ----------------------------------------------------------
    @cached_property
    def _edge_data(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return topology.edge_face_incidence(self.cells)

    @property
    def edges(self) -> np.ndarray:
        """Unique edges as sorted vertex pairs, shape ``(e, 2)``."""
        return self._edge_data[0]

    @property
    def edge_triangle_counts(self) -> np.ndarray:
        """Number of triangles at each edge, shape ``(e,)``."""
        return self._edge_data[2]

    @property
    def boundary_edges(self) -> np.ndarray:
        """Edges that belong to exactly one triangle, shape ``(b, 2)``."""
        return self.edges[self.edge_triangle_counts == 1]

    @property
    def nonmanifold_edges(self) -> np.ndarray:
        """Edges shared by more than two triangles, shape ``(k, 2)``."""
        return self.edges[self.edge_triangle_counts > 2]

    @cached_property
    def nonmanifold_vertices(self) -> np.ndarray:
        """Vertices where several edge-connected fans of triangles meet (bow-ties)."""
        return np.flatnonzero(topology.count_vertex_fans(self.n_points, self.cells, self._edge_data) > 1)

    @property
    def is_closed(self) -> bool:
        """Whether the surface has no boundary edges."""
        return not bool(np.any(self.edge_triangle_counts == 1))

    @property
    def is_manifold(self) -> bool:
        """Whether every edge has one or two triangles and every vertex a single fan."""
        return len(self.nonmanifold_edges) == 0 and len(self.nonmanifold_vertices) == 0

    @cached_property
    def is_orientable(self) -> bool:
        """Whether the triangles can be oriented consistently."""
        return topology.is_orientable(self.cells)

    @cached_property
    def is_consistently_oriented(self) -> bool:
        """Whether neighbouring triangles already have compatible orientations."""
        return topology.is_consistently_oriented(self.cells)

    @cached_property
    def _components(self) -> tuple[int, np.ndarray]:
        return topology.vertex_components(self.n_points, self.cells)

    @property
    def n_components(self) -> int:
        """Number of connected components."""
        return self._components[0]

    @property
    def component_labels(self) -> np.ndarray:
        """Component of each vertex (``-1`` for unused vertices)."""
        return self._components[1]

    @property
    def euler_characteristic(self) -> int:
        """V − E + F over the used vertices."""
        return int(len(self.used_vertices) - len(self.edges) + self.n_cells)

    def check_manifold_edges(self) -> None:
        """Raise :class:`~shapedna.errors.NonManifoldError` if an edge has more than two triangles."""
        from ...errors import NonManifoldError

        bad = self.nonmanifold_edges
        if len(bad):
            where = f" in {self.source}" if self.source else ""
            welded = any(note.startswith(WELD_NOTE_PREFIX) for note in self.notes)
            weld = (
                " (after welding every coincident vertex, --weld all; the default --weld manifold, Python "
                "weld=True, makes no weld that leaves an edge like this)"
            )
            raise NonManifoldError(
                f"{len(bad)} edges{where} are shared by more than two triangles{weld if welded else ''} (first: "
                f"vertices {bad[0].tolist()}); the Laplace–Beltrami operator needs a manifold surface: split the "
                "sheets, or accept the graph-like result with --allow-nonmanifold (Python: allow_nonmanifold=True)",
                edges=bad,
            )

    def check_duplicates(self) -> None:
        """Raise :class:`~shapedna.errors.DuplicateCellError` if a triangle is listed twice (it would count twice)."""
        dup = quality.duplicate_cells(self.cells)
        if len(dup):
            where = f" in {self.source}" if self.source else ""
            i, j = dup[0]
            raise DuplicateCellError(
                f"{len(dup)} triangles{where} repeat another triangle's vertices (first: triangle {i} = "
                f"triangle {j} = {self.cells[j].tolist()}), which would count their area twice; delete the "
                "copies (e.g. MeshLab's 'Remove Duplicate Faces'), or give a second sheet its own vertices",
                cells=dup,
            )

    # -- the shape protocol --------------------------------------------------
    @property
    def has_boundary(self) -> bool:
        """Whether some edge belongs to one triangle only."""
        return len(self.boundary_edges) > 0

    def content_hash(self) -> str:
        """SHA-256 of the points and triangles."""
        return mesh_hash(self.points, self.cells)

    def cell_geometry(self) -> CellGeometry:
        """Straight triangles glued by their vertex numbers (with their edges, if the checks numbered them)."""
        known = self.__dict__.get("_edge_data")
        return CellGeometry(self.cells, self.n_points, points=self.points, edges=known[:2] if known else None)

    def stacked_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """The points and triangles."""
        return self.points, self.cells

    def validate(self, *, allow_nonmanifold: bool = False) -> tuple[str, ...]:
        """Repeated triangles and non-manifold edges (unless allowed) are errors; bow-tie vertices are a note."""
        self.check_duplicates()
        if not allow_nonmanifold:
            self.check_manifold_edges()
        if not len(self.nonmanifold_vertices):
            return ()
        note = f"{len(self.nonmanifold_vertices)} non-manifold (bow-tie) vertices"
        logger.warning("%s: %s", self.source, note)
        return (note,)

    def repaired(self, repair: str | None) -> TriangleMesh:
        """``"drop-degenerate"``: without its zero-area triangles (see :func:`~.repair.remove_degenerate_triangles`)."""
        if repair == "drop-degenerate" and len(self.degenerate_triangles()):
            return remove_degenerate_triangles(self)[0]
        return self

    def refinements(self, ratio: float, rebuild: Rebuild | None = None) -> Iterator[tuple[TriangleMesh, str]]:
        """A built-in mesh is rebuilt with shorter edges; a mesh file is subdivided at its edge midpoints.

        Subdivision keeps the polyhedral surface (at most :data:`MAX_SUBDIVISIONS` times).
        """
        if rebuild is not None:
            yield from rebuilt_finer(self.mean_edge_length * ratio, rebuild)
            return
        mesh = self
        for level in range(1, MAX_SUBDIVISIONS + 1):
            mesh = mesh.subdivided()
            yield mesh, f"midpoint subdivision ×{level}"

    def as_triangle_mesh(self) -> TriangleMesh:
        """The mesh itself."""
        return self

    # -- new meshes --------------------------------------------------------
    def transformed(self, matrix: np.ndarray | None = None, offset: np.ndarray | None = None) -> TriangleMesh:
        """Mesh with points ``x @ matrix.T + offset`` (same cells and provenance)."""
        pts = self.points
        if matrix is not None:
            pts = pts @ np.asarray(matrix, dtype=np.float64).T
        if offset is not None:
            pts = pts + np.asarray(offset, dtype=np.float64)
        facts = {"polyhedral": self.polyhedral, "corner_term": self.corner_term}
        return TriangleMesh(pts, self.cells, source=self.source, notes=self.notes, **facts)

    def subdivided(self, levels: int = 1) -> TriangleMesh:
        """Each triangle split into four at its edge midpoints, ``levels`` times: the same polyhedral surface, finer."""
        points, cells = topology.midpoint_subdivided(self.points, self.cells, levels)
        return TriangleMesh(
            points,
            cells,
            source=f"{self.source} (midpoint subdivision ×{levels})",
            polyhedral=self.polyhedral,
            corner_term=self.corner_term,
        )

    def discrete_constant_term(self) -> float:
        """c₀ of the heat trace of this polyhedral surface: its cone (and corner) sum, see
        :func:`~shapedna.geometry.mesh.subdivision.cone_constant_term`."""
        return cone_sum(self.points, self.cells, self.boundary_edges)

    def scaled(self, factor: float) -> TriangleMesh:
        """Mesh scaled by ``factor`` about the origin."""
        return self.transformed(np.eye(3) * float(factor))


#: The repairs :func:`shapedna.geometry.load_shape` applies on request.
REPAIRS = ("drop-degenerate",)


@dataclass(frozen=True)
class RepairReport:
    """What a requested repair changed.

    Attributes
    ----------
    action : str
        Name of the repair.
    removed_cells : numpy.ndarray
        Indices (in the input mesh) of the removed cells.
    message : str
        One-line human-readable summary.
    """

    action: str
    removed_cells: np.ndarray
    message: str


def remove_degenerate_triangles(
    mesh: TriangleMesh, tolerance: float = DEGENERACY_TOLERANCE
) -> tuple[TriangleMesh, RepairReport]:
    """Drop triangles of (numerically) zero area.

    Zero-area triangles carry no area and no Dirichlet energy in the limit, so
    dropping them is the natural reading of such a mesh; but the connectivity
    changes (vertices may end up on edges of neighbours, making the P1 space
    non-conforming there), so the spectrum is that of a *different* mesh.  This
    only happens when asked for, and the report says what was removed.
    """
    bad = mesh.degenerate_triangles(tolerance)
    keep = np.setdiff1d(np.arange(mesh.n_cells), bad)
    msg = f"removed {len(bad)} zero-area triangles of {mesh.n_cells}"
    if len(keep) == 0:
        raise EmptyMeshError(f"all {mesh.n_cells} triangles of {mesh.source or 'the mesh'} have zero area")
    logger.warning("%s%s", msg, f" from {mesh.source}" if mesh.source else "")
    new = TriangleMesh(
        mesh.points,
        mesh.cells[keep],
        source=mesh.source,
        notes=(*mesh.notes, msg),
        polyhedral=mesh.polyhedral,
        corner_term=mesh.corner_term,
    )
    return new, RepairReport("drop-degenerate", bad, msg)
