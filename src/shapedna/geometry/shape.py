"""The shape protocol: the few questions every kind of shape answers itself.

:func:`shapedna.compute_spectrum` and :func:`shapedna.fem.discretize` ask a
shape only what :class:`Shape` declares — its dimension, components, boundary,
content hash, how to check and repair itself, how to refine itself, and its
cells (:class:`CellGeometry`).  They never ask what type it is.  A new kind of
shape (CAD faces, say) is one subclass of :class:`Shape` and, if it comes from
files, one reader registered in :mod:`shapedna.geometry.io`; nothing else
changes.  Geometry knows nothing of finite elements: a shape describes its
cells and how they are glued, the discretization turns that into elements.
"""

from __future__ import annotations

import hashlib
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..errors import ShapeSpecError

__all__ = ["CellGeometry", "Rebuild", "Shape", "mesh_hash", "rebuilt_finer"]

#: ``h -> Shape``: the same shape built again with target edge length ``h`` (a built-in shape's spec).
Rebuild = Callable[[float], "Shape"]


@dataclass(frozen=True, eq=False)
class CellGeometry:
    """What the discretization needs from a shape: its cells, how to evaluate them, how they are glued.

    Attributes
    ----------
    cells : (m, d + 1) int array
        Vertex ids of every cell: triangles (d = 2) or tetrahedra (d = 3).
    n_vertices : int
        Number of vertex ids; ``Spectrum.vertex_dofs`` is indexed by them.
    points : (n_vertices, 3) array or None
        Vertex coordinates of straight (affine) cells; ``None`` when the cells are curved.
    cell_map : object or None
        Curved cells: an object with ``evaluate(ref_points) -> (x, J)`` (``x``
        ``(m, q, 3)``, ``J`` ``(m, q, 3, d)``, cells in the vertex order of
        ``cells``), ``n_cells``, ``ref_dim``, ``space_dim`` and ``is_affine``
        (the :class:`shapedna.fem.mapping.CellMap` interface).  ``None`` for
        straight cells.  Glued by vertex numbers, the cells must list their
        vertices in ascending order (the order that orients the degrees of freedom).
    glue_by_position : bool
        ``False``: cells that share vertex ids share their degrees of freedom
        (a mesh).  ``True``: degrees of freedom whose nodes map to the same
        point of space are one (periodic seams, poles, shared patch edges);
        ``cells`` then only numbers the vertices.
    boundary_projection : callable or None
        ``(N, 3) → (N, 3)``: nodes on boundary facets are moved onto the true
        boundary, giving curved (isoparametric) cells of the element's degree.
    edges : ((e, 2), (m, 3)) int arrays or None
        Triangles whose edges are already numbered (a validated mesh): the distinct edges as sorted
        vertex pairs in lexicographic order, and each triangle's edge ids for its local edges
        ``(0, 1), (0, 2), (1, 2)`` in the vertex order of ``cells``; the DOF map then does not number
        them again.
    """

    cells: np.ndarray
    n_vertices: int
    points: np.ndarray | None = None
    cell_map: Any = None
    glue_by_position: bool = False
    boundary_projection: Callable[[np.ndarray], np.ndarray] | None = None
    edges: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        if (self.points is None) == (self.cell_map is None):
            raise ValueError("a cell geometry has either straight cells (points) or curved ones (a cell map)")

    @property
    def ref_dim(self) -> int:
        """Dimension of the reference cell: 2 (triangles) or 3 (tetrahedra)."""
        return self.cells.shape[1] - 1


class Shape(ABC):
    """A surface or solid that can be discretized: the questions every kind of shape answers.

    Subclasses set :attr:`dim` and provide ``source`` and ``notes`` attributes
    and the abstract members; the others have defaults that fit shapes with
    nothing to check, repair or refine.
    """

    __slots__ = ()

    #: 2 for surfaces, 3 for solids.
    dim: ClassVar[int]
    #: The cells are a polyhedral stand-in for a curved surface or solid (mesh data: files, arrays,
    #: ``icosphere``): P2+ bounds then leave out how the polyhedron approximates it.  Exact
    #: geometries (parametric, CAD, implicit) and the flat built-in polytopes (square, rectangle,
    #: box, cube) are not.
    polyhedral: bool = False
    #: The constant term of the heat trace is a plane polygon's corner term ``Σ (π² − α²)/(24πα)``,
    #: not ``χ/6`` (``polygon:`` shapes).
    corner_term: bool = False
    #: Provenance: a path, a shape spec or a description.
    source: str
    #: What happened to the shape on the way in (triangulation, repairs, …).
    notes: tuple[str, ...]

    @property
    @abstractmethod
    def n_components(self) -> int:
        """Number of connected components (one zero eigenvalue each for Neumann conditions)."""

    @property
    @abstractmethod
    def has_boundary(self) -> bool:
        """Whether the shape has a boundary (where Dirichlet conditions apply)."""

    @abstractmethod
    def content_hash(self) -> str:
        """SHA-256 of the discrete geometry: equal shapes give equal hashes (the store's key)."""

    @abstractmethod
    def cell_geometry(self) -> CellGeometry:
        """The cells, their evaluator and their gluing (see :class:`CellGeometry`)."""

    @abstractmethod
    def stacked_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex points ``(n_vertices, 3)`` and cells in the numbering of :attr:`CellGeometry.cells`.

        ``Spectrum.vertex_dofs`` maps these vertices to degrees of freedom (for plots).
        """

    def validate(self, *, allow_nonmanifold: bool = False) -> tuple[str, ...]:
        """Raise a :class:`~shapedna.errors.MeshError` if no spectrum can be computed; return warnings as notes."""
        return ()

    def repaired(self, repair: str | None) -> Shape:
        """The shape after the requested repair (see :data:`~shapedna.geometry.mesh.triangle.REPAIRS`), in its notes."""
        return self

    def discrete_constant_term(self) -> float | None:
        """c₀ of the heat trace of the discrete shape itself, where it differs from the smooth one (meshes).

        ``None`` for exact geometries, whose c₀ is the smooth one (χ/6, or a polygon's corner term).
        """
        return None

    def refinements(self, ratio: float, rebuild: Rebuild | None = None) -> Iterator[tuple[Shape, str]]:
        """Finer versions of the same shape, coarsest first, each with what was done.

        ``ratio`` (< 1) is the first guess at how much shorter the edges should
        be; ``rebuild`` builds a built-in shape again at a given edge length.
        Shapes that cannot be refined give nothing.
        """
        return iter(())

    def own_solid(self, h: float | None = None) -> Shape | None:
        """The solid this surface bounds, meshed by the shape's own means (CAD: gmsh); None: use TetGen."""
        return None

    def as_triangle_mesh(self) -> Shape:
        """The surface as the :class:`~shapedna.geometry.TriangleMesh` through its vertices (to mesh its inside)."""
        raise ShapeSpecError(f"a {type(self).__name__} is not a surface: it has no triangle mesh")


def mesh_hash(points: np.ndarray, cells: np.ndarray) -> str:
    """SHA-256 of a mesh's float64 points and int64 cells (the content hash of every straight mesh)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(points).tobytes())
    h.update(np.ascontiguousarray(cells, dtype=np.int64).tobytes())
    return h.hexdigest()


def rebuilt_finer(h: float, rebuild: Rebuild, *, tries: int = 12, factor: float = 1.2) -> Iterator[tuple[Shape, str]]:
    """A built-in shape rebuilt with edge length ``h``, then ``h / factor``, … (``tries`` times)."""
    for _ in range(tries):
        yield rebuild(h), f"h = {h:.3g}"
        h /= factor
