"""Parametrized surfaces and solids: simplicial parameter domains, their maps, and how they are glued.

The finite elements live on the parameter simplices and every integral is
evaluated on the true shape through the map (:class:`ParametricCellMap`), so
the geometry carries no discretization error.  Where patches (or the two
sides of one patch) map to the same points — a periodic seam, a pole, a
shared edge of two patches — the degrees of freedom are glued by position
(:attr:`shapedna.geometry.shape.CellGeometry.glue_by_position`).
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ...errors import EmptyMeshError, MeshError
from ..mesh import topology
from ..shape import CellGeometry, Rebuild, Shape, rebuilt_finer
from .maps import ParametricMap, ParametricPatch, SurfaceMap

if TYPE_CHECKING:
    from ..mesh.triangle import TriangleMesh

__all__ = ["ParametricCellMap", "ParametricShape", "ParametricSolid", "ParametricSurface"]


class ParametricCellMap:
    """Cells of parametrized patches: ``ξ ↦ φ(uv₀ + Jₚ ξ)`` with ``J = ∂φ/∂u · Jₚ``.

    Works for surfaces (parameter triangles, ``J`` 3×2) and solids
    (parameter tetrahedra, ``J`` 3×3) alike: ``ref_dim`` is the dimension of
    the parameter domain.  It has the :class:`shapedna.fem.mapping.CellMap` interface.

    Parameters
    ----------
    patches : sequence of (uv, cells, map)
        Parameter points ``(n, d)``, parameter simplices ``(m, d + 1)`` (vertex
        order defines the map) and an object with ``evaluate(uv) -> (x, J)``.
        Cells of all patches are numbered consecutively; all patches must
        have the same ``d``.
    """

    is_affine = False
    space_dim = 3

    def __init__(self, patches) -> None:
        self._patches = []
        dims = set()
        for uv, cells, surface in patches:
            v = np.asarray(uv, dtype=np.float64)[np.asarray(cells)]  # (m, d + 1, d)
            origin = v[:, 0]
            jp = (v[:, 1:] - v[:, :1]).transpose(0, 2, 1)  # (m, d, d): columns uv_i - uv_0
            self._patches.append((origin, jp, surface))
            dims.add(v.shape[2])
        if len(dims) != 1:
            raise ValueError(f"all patches of a cell map need the same parameter dimension, got {sorted(dims)}")
        self.ref_dim = dims.pop()
        self.n_cells = sum(len(o) for o, _, _ in self._patches)

    def parameter_points(self, ref_points: np.ndarray) -> list[np.ndarray]:
        """Parameter coordinates ``(m, q, d)`` of the reference points, per patch."""
        ref = np.asarray(ref_points, dtype=np.float64)
        return [o[:, None, :] + np.einsum("mab,qb->mqa", jp, ref) for o, jp, _ in self._patches]

    def evaluate(self, ref_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(m, q, 3)`` and Jacobians ``(m, q, 3, d)`` at ``ref_points`` ``(q, d)``."""
        xs, js = [], []
        d = self.ref_dim
        for uvq, (_, jp, surface) in zip(self.parameter_points(ref_points), self._patches, strict=True):
            m, q, _ = uvq.shape
            x, jphi = surface.evaluate(uvq.reshape(-1, d))
            xs.append(x.reshape(m, q, 3))
            js.append(np.einsum("mqsa,mab->mqsb", jphi.reshape(m, q, 3, d), jp))
        return np.concatenate(xs), np.concatenate(js)


#: The name of a map made without one.
_DEFAULT_MAP_NAME = next(f.default for f in dataclasses.fields(ParametricMap) if f.name == "name")


def _patches_hash(patches: Sequence[ParametricPatch]) -> str:
    """SHA-256 of each patch's map name and parameter simplices, and of an unnamed map's vertex images.

    A map's name stands for the map (the built-in shapes name every parameter; a moved map names
    its matrix: :func:`_moved_patches`), so stored hashes stay those of earlier versions.  A map
    left with the default name (moved or not) is hashed by the images of its parameter vertices,
    so that two such maps are two shapes: the store and ``identify`` take one hash for one shape.
    """
    h = hashlib.sha256()
    for p in patches:
        h.update(p.surface.name.encode())
        h.update(np.ascontiguousarray(p.uv).tobytes())
        h.update(np.ascontiguousarray(p.cells, dtype=np.int64).tobytes())
        if p.surface.name.split("∘")[0] == _DEFAULT_MAP_NAME:  # unnamed, or unnamed and moved
            h.update(np.ascontiguousarray(p.surface.point(np.ascontiguousarray(p.uv)), dtype="<f8").tobytes())
    return h.hexdigest()


def _moved_patches(patches: Sequence[ParametricPatch], m: np.ndarray, t: np.ndarray) -> tuple[ParametricPatch, ...]:
    """The patches with every map followed by ``x ↦ M x + t``."""

    def wrap(s: SurfaceMap) -> SurfaceMap:
        jac = None
        if s.jacobian is not None:
            sj = s.jacobian

            def jac(uv: np.ndarray, sj=sj) -> np.ndarray:
                return np.einsum("ij,njk->nik", m, sj(uv))

        name = f"{s.name}∘affine[{hashlib.sha256(np.r_[m.ravel(), t].astype('<f8').tobytes()).hexdigest()[:12]}]"
        return type(s)(lambda uv, sp=s.point: sp(uv) @ m.T + t, jac, name=name, fd_step=s.fd_step)

    return tuple(ParametricPatch(p.uv, p.cells, wrap(p.surface)) for p in patches)


def _similarity_factor(m: np.ndarray) -> float | None:
    """``s`` if ``M`` is ``s`` times an orthogonal matrix, else None."""
    s = abs(np.linalg.det(m)) ** (1 / 3)
    return s if np.allclose(m.T @ m, s * s * np.eye(3), rtol=1e-12, atol=1e-12 * s * s) else None


class ParametricShape(Shape):
    """What parametrized surfaces and solids share: patches glued by position, a content hash, moves.

    Subclasses are frozen dataclasses with the fields ``patches``, ``source``
    and ``notes`` and set :attr:`dim`.
    """

    __slots__ = ()
    patches: tuple[ParametricPatch, ...]

    def _check_patches(self, what: str, hint: str) -> None:
        patches = tuple(self.patches)
        if not patches:
            raise EmptyMeshError(f"a parametric {what} needs at least one patch")
        wrong = [p.surface.name for p in patches if p.surface.param_dim != self.dim]
        if wrong:
            raise MeshError(hint.format(name=wrong[0]))
        object.__setattr__(self, "patches", patches)

    @property
    def n_cells(self) -> int:
        """Total number of parameter simplices."""
        return sum(p.n_cells for p in self.patches)

    def vertex_points(self) -> list[np.ndarray]:
        """Images of the parameter vertices, per patch."""
        return [p.surface.evaluate(p.uv)[0] for p in self.patches]

    def content_hash(self) -> str:
        """SHA-256 of the parameter simplices, the map names and the vertex images (:func:`_patches_hash`)."""
        return _patches_hash(self.patches)

    def _stacked_cells(self) -> np.ndarray:
        """Cells of all patches, vertices numbered consecutively patch after patch."""
        offsets = np.cumsum([0] + [len(p.uv) for p in self.patches])
        return np.vstack([p.cells + o for p, o in zip(self.patches, offsets, strict=False)])

    def stacked_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex images of all patches and their cells, numbered consecutively (not glued)."""
        return np.vstack(self.vertex_points()), self._stacked_cells()

    def cell_geometry(self) -> CellGeometry:
        """The parameter simplices of all patches, curved through their maps, glued by position."""
        cells = self._stacked_cells()
        cell_map = ParametricCellMap([(p.uv, p.cells, p.surface) for p in self.patches])
        return CellGeometry(cells, sum(len(p.uv) for p in self.patches), cell_map=cell_map, glue_by_position=True)

    @cached_property
    def _glued_topology(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vertex points, the distinct glued vertices (first index of each) and the cells not collapsed."""
        pts, cells = self.stacked_mesh()
        labels = topology.coincident_labels(pts)
        _, first = np.unique(labels, return_index=True)
        cells = labels[cells]
        s = np.sort(cells, axis=1)
        keep = np.all(s[:, 1:] != s[:, :-1], axis=1)  # cells collapsed at poles or axes drop out
        return pts[first], first, cells[keep]

    @property
    def n_components(self) -> int:
        """Connected components after gluing."""
        pts, _, cells = self._glued_topology
        return topology.vertex_components(len(pts), cells)[0]

    @property
    def has_boundary(self) -> bool:
        """Whether, after gluing, some facet belongs to one cell only."""
        return len(topology.boundary_facets(self._glued_topology[2])) > 0

    def transformed(self, matrix: np.ndarray | None = None, offset: Sequence[float] | None = None) -> ParametricShape:
        """The shape moved by ``x ↦ M x + t`` (same parametrization)."""
        m = np.eye(3) if matrix is None else np.asarray(matrix, dtype=np.float64)
        t = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        return dataclasses.replace(self, patches=_moved_patches(self.patches, m, t), **self._moved_measure(m))

    def _moved_measure(self, m: np.ndarray) -> dict[str, float | None]:
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class ParametricSurface(ParametricShape):
    """A surface given by one or more parametrized patches (glued where they meet).

    Attributes
    ----------
    patches : tuple of ParametricPatch
    source : str
        Shape spec or description (provenance).
    exact_area : float or None
        The true area when the shape knows it (for reports and tests).
    notes : tuple of str
    """

    dim: ClassVar[int] = 2

    patches: tuple[ParametricPatch, ...]
    source: str = ""
    exact_area: float | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        self._check_patches("surface", "{name} has 3-D parameters: a solid, use ParametricSolid")

    @classmethod
    def single(
        cls,
        uv: np.ndarray,
        cells: np.ndarray,
        surface: SurfaceMap,
        *,
        source: str = "",
        exact_area: float | None = None,
    ) -> ParametricSurface:
        """A surface of one patch."""
        return cls((ParametricPatch(uv, cells, surface),), source=source or surface.name, exact_area=exact_area)

    def validate(self, *, allow_nonmanifold: bool = False) -> tuple[str, ...]:
        """Patches meeting along a curve without shared vertices (a slit) are an error."""
        from .conformity import check_conforming

        check_conforming(self.patches, source=self.source)
        return ()

    def refinements(self, ratio: float, rebuild: Rebuild | None = None) -> Iterator[tuple[ParametricSurface, str]]:
        """A built-in surface is rebuilt with shorter edges; other surfaces are not refined."""
        if rebuild is not None:
            h = np.sqrt((self.exact_area or 1.0) / max(1, self.n_cells))
            yield from rebuilt_finer(float(h) * ratio, rebuild)

    def as_triangle_mesh(self) -> TriangleMesh:
        """Triangle mesh through the images of the parameter vertices, glued by position."""
        from ..mesh.triangle import TriangleMesh

        pts, _, tris = self._glued_topology
        return TriangleMesh(pts, tris, source=self.source)

    def _moved_measure(self, m: np.ndarray) -> dict[str, float | None]:
        s = _similarity_factor(m)
        return {"exact_area": self.exact_area * s * s if self.exact_area is not None and s is not None else None}


@dataclass(frozen=True, eq=False)
class ParametricSolid(ParametricShape):
    """A solid given by tetrahedrized 3-D parameter domains and maps with 3×3 Jacobians.

    Patches are glued where they map to the same points, as for surfaces;
    boundary faces are the faces that no other tetrahedron shares after
    gluing.

    Attributes
    ----------
    patches : tuple of ParametricPatch
        Each with a :class:`~shapedna.geometry.parametric.maps.SolidMap`.
    source : str
    exact_volume : float or None
    notes : tuple of str
    """

    dim: ClassVar[int] = 3

    patches: tuple[ParametricPatch, ...]
    source: str = ""
    exact_volume: float | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        self._check_patches("solid", "patches of a parametric solid need SolidMaps (3-D parameters); {name} is not one")

    def _moved_measure(self, m: np.ndarray) -> dict[str, float | None]:
        s = _similarity_factor(m)
        return {"exact_volume": self.exact_volume * s**3 if self.exact_volume is not None and s is not None else None}
