"""CAD parts as shapes: the B-Rep faces as exact patches glued by topology, and meshed solids.

:class:`CadSurface` is the union of a model's faces, each an exact patch
(:mod:`.faces`), glued by gmsh's node tags: faces that share a B-Rep edge share
their nodes there, faces that only touch do not.  Its cell map evaluates the
faces' own surfaces through gmsh at the quadrature points, so it opens a gmsh
session (:func:`~.session.gmsh_session`) and imports the file again for each
evaluation; the file's SHA-256 is checked so that a file changed since it was
read is an error, not a different shape.

:class:`CadSolid` is gmsh's tetrahedral mesh of the model's volumes with
second-order nodes placed on the geometry (curved boundary faces):
quadratic cells, whatever the element degree.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ...errors import CadFileError
from ..mesh import topology
from ..shape import CellGeometry, Rebuild, Shape
from .faces import FacePatch, evaluate_patch
from .session import gmsh_session, import_model

if TYPE_CHECKING:
    from ..mesh.triangle import TriangleMesh

__all__ = ["CadSolid", "CadSource", "CadSurface", "QuadraticTetMap"]


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass(frozen=True)
class CadSource:
    """How a CAD model was read: the file, its hash, the unit conversion, healing and mesh size.

    Attributes
    ----------
    path : Path
    digest : str
        SHA-256 of the file when it was read.
    target_unit : str
        OpenCASCADE's unit that STEP/IGES coordinates were converted to ("" : none).
    heal : float or None
        Healing and sewing tolerance (None: no healing).
    h : float
        Target mesh size (largest element size given to gmsh).
    unit : str or None
        The unit asked for (``--unit``), None: the file's own.
    h_given : bool
        Whether ``h`` was asked for (False: the default size, which a solid's meshing may change).
    """

    path: Path
    digest: str
    target_unit: str = ""
    heal: float | None = None
    h: float = 0.0
    unit: str | None = None
    h_given: bool = True
    #: the readers that made this source (``read_cad``, ``read_cad_solid``), to mesh the file again
    readers: tuple[Callable[..., Shape], Callable[..., Shape]] | None = field(default=None, compare=False, repr=False)

    def reread(self, h: float | None, *, solid: bool = False) -> Shape:
        """The same file read again with mesh size ``h``: its faces, or its volumes (``solid``)."""
        if self.readers is None:
            raise CadFileError(f"{self.path}: this model was not read from its file, so it cannot be meshed again")
        return self.readers[1 if solid else 0](self.path, h=h, unit=self.unit, heal=self.heal)

    def key(self) -> str:
        """What identifies the geometry and the mesh (for content hashes)."""
        return f"{self.digest};unit={self.target_unit};heal={self.heal};h={self.h!r}"

    def open(self):
        """A gmsh session with the model imported again (a context manager yielding gmsh)."""
        return _Reimported(self)


class _Reimported:
    def __init__(self, source: CadSource) -> None:
        self.source = source
        self._session = gmsh_session()

    def __enter__(self):
        if file_digest(self.source.path) != self.source.digest:
            raise CadFileError(f"{self.source.path} has changed since it was read; read it again")
        gmsh = self._session.__enter__()
        try:
            import_model(gmsh, self.source.path, target_unit=self.source.target_unit, heal=self.source.heal)
        except BaseException:
            self._session.__exit__(None, None, None)
            raise
        return gmsh

    def __exit__(self, *exc) -> None:
        self._session.__exit__(*exc)


class CadCellMap:
    """The faces' cells evaluated on the faces' own surfaces (the :class:`~shapedna.fem.mapping.CellMap` interface)."""

    is_affine = False
    space_dim = 3
    ref_dim = 2

    def __init__(self, source: CadSource, patches: tuple[FacePatch, ...]) -> None:
        self.source = source
        self.patches = patches
        self.n_cells = sum(p.n_cells for p in patches)

    def evaluate(self, ref_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(m, q, 3)`` and Jacobians ``(m, q, 3, 2)`` at ``ref_points`` ``(q, 2)``, faces in order."""
        with self.source.open() as gmsh:
            parts = [evaluate_patch(gmsh, p, ref_points) for p in self.patches]
        return np.concatenate([x for x, _ in parts]), np.concatenate([j for _, j in parts])


@dataclass(frozen=True, eq=False)
class CadSurface(Shape):
    """The faces of a CAD model: exact patches glued along shared B-Rep edges.

    Attributes
    ----------
    cad : CadSource
        The file and how it was read.
    patches : tuple of FacePatch
        One per B-Rep face.
    points : (n, 3) array
        Positions of the mesh nodes (the vertex ids of the patches' cells).
    area : float
        The faces' area from OpenCASCADE (``occ.getMass``).
    n_faces, n_bodies : int
        B-Rep faces; volumes and free shells in the file.
    source : str
    notes : tuple of str
    """

    dim: ClassVar[int] = 2

    cad: CadSource
    patches: tuple[FacePatch, ...]
    points: np.ndarray
    area: float
    n_bodies: int = 1
    source: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_faces(self) -> int:
        """Number of B-Rep faces."""
        return len(self.patches)

    @cached_property
    def _cells(self) -> np.ndarray:
        return np.vstack([p.cells for p in self.patches])

    @property
    def n_components(self) -> int:
        """Connected components of the glued faces."""
        return topology.vertex_components(len(self.points), self._cells)[0]

    @property
    def has_boundary(self) -> bool:
        """Whether some mesh edge belongs to one triangle only (an open shell, a trimmed face)."""
        return len(topology.boundary_facets(self._cells)) > 0

    def content_hash(self) -> str:
        """SHA-256 of the file, how it was read, and the parameter triangles."""
        h = hashlib.sha256(self.cad.key().encode())
        for p in self.patches:
            h.update(np.ascontiguousarray(p.cells, dtype=np.int64).tobytes())
            h.update(np.ascontiguousarray(p.uv).tobytes())
        return h.hexdigest()

    def cell_geometry(self) -> CellGeometry:
        """The faces' triangles (ascending vertex ids), curved onto the faces, glued by gmsh's node tags."""
        return CellGeometry(self._cells, len(self.points), cell_map=CadCellMap(self.cad, self.patches))

    def stacked_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """Node positions and the faces' triangles."""
        return self.points, self._cells

    def as_triangle_mesh(self) -> TriangleMesh:
        """The straight triangles through the nodes (the part's tessellation at this mesh size)."""
        from ..mesh.triangle import TriangleMesh

        return TriangleMesh(self.points, self._cells, source=self.source)

    def refinements(self, ratio: float, rebuild: Rebuild | None = None) -> Iterator[tuple[CadSurface, str]]:
        """The part meshed again by gmsh with mesh size ``h · ratio``, then 1.2 times smaller, … (12 tries)."""
        h = self.cad.h * ratio
        for _ in range(12):
            yield self.cad.reread(h), f"h = {h:.3g}"
            h /= 1.2

    def own_solid(self, h: float | None = None) -> CadSolid:
        """The model's volumes meshed by gmsh, boundary nodes on the exact faces (instead of TetGen)."""
        return self.cad.reread(h or (self.cad.h if self.cad.h_given else None), solid=True)


# -- solids ----------------------------------------------------------------------------------------------------

#: Edges of a tetrahedron (corner pairs) in the order of :class:`QuadraticTetMap`'s edge nodes.
TET_EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


class QuadraticTetMap:
    """Quadratic tetrahedra: corners then edge nodes (:data:`TET_EDGES`), corners ascending.

    ``x(λ) = Σ λᵢ(2λᵢ − 1) Xᵢ + Σ 4 λᵢλⱼ Xᵢⱼ``; the :class:`~shapedna.fem.mapping.CellMap` interface.
    """

    is_affine = False
    space_dim = 3
    ref_dim = 3

    def __init__(self, nodes: np.ndarray) -> None:
        self.nodes = np.asarray(nodes, dtype=np.float64)  # (m, 10, 3)
        self.n_cells = len(self.nodes)

    def evaluate(self, ref_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(m, q, 3)`` and Jacobians ``(m, q, 3, 3)`` at ``ref_points`` ``(q, 3)``."""
        ref = np.asarray(ref_points, dtype=np.float64)
        lam = np.column_stack([1.0 - ref.sum(axis=1), ref])  # (q, 4)
        dlam = np.vstack([-np.ones(3), np.eye(3)])  # (4, 3)
        n = np.empty((len(ref), 10))
        dn = np.empty((len(ref), 10, 3))
        n[:, :4] = lam * (2 * lam - 1)
        dn[:, :4] = (4 * lam - 1)[:, :, None] * dlam[None]
        for e, (i, j) in enumerate(TET_EDGES):
            n[:, 4 + e] = 4 * lam[:, i] * lam[:, j]
            dn[:, 4 + e] = 4 * (lam[:, j, None] * dlam[i] + lam[:, i, None] * dlam[j])
        x = np.einsum("qi,mis->mqs", n, self.nodes, optimize=True)
        jac = np.einsum("qid,mis->mqsd", dn, self.nodes, optimize=True)
        return x, jac


@dataclass(frozen=True, eq=False)
class CadSolid(Shape):
    """The volumes of a CAD model: gmsh's quadratic tetrahedra with boundary nodes on the B-Rep faces.

    Attributes
    ----------
    cad : CadSource
    cells : (m, 4) int array
        Corner vertex ids, ascending in each row.
    nodes : (m, 10, 3) array
        Corner and edge-node positions of each cell (see :class:`QuadraticTetMap`).
    points : (n, 3) array
        Corner positions.
    volume : float
        The volumes' volume from OpenCASCADE.
    source : str
    notes : tuple of str
    """

    dim: ClassVar[int] = 3

    cad: CadSource
    cells: np.ndarray
    nodes: np.ndarray
    points: np.ndarray
    volume: float
    source: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_components(self) -> int:
        """Connected components of the tetrahedra."""
        return topology.vertex_components(len(self.points), self.cells)[0]

    @property
    def has_boundary(self) -> bool:
        """A solid always has a boundary."""
        return True

    def content_hash(self) -> str:
        """SHA-256 of the file, how it was read, and the quadratic cells."""
        h = hashlib.sha256((self.cad.key() + ";solid").encode())
        h.update(np.ascontiguousarray(self.cells, dtype=np.int64).tobytes())
        h.update(np.ascontiguousarray(self.nodes).tobytes())
        return h.hexdigest()

    def cell_geometry(self) -> CellGeometry:
        """The tetrahedra (ascending corners), quadratic, glued by gmsh's node tags."""
        return CellGeometry(self.cells, len(self.points), cell_map=QuadraticTetMap(self.nodes))

    def stacked_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """Corner positions and tetrahedra."""
        return self.points, self.cells

    def refinements(self, ratio: float, rebuild: Rebuild | None = None) -> Iterator[tuple[CadSolid, str]]:
        """The volumes meshed again with mesh size ``h · ratio``, then 1.2 times smaller, … (12 tries)."""
        h = self.cad.h * ratio
        for _ in range(12):
            yield self.cad.reread(h, solid=True), f"h = {h:.3g}"
            h /= 1.2
