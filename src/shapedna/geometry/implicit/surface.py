"""Smooth closed surfaces ``{F = 0}`` with exact geometry: flat triangles projected onto the surface.

An :class:`ImplicitSurface` is a triangle mesh whose vertices lie on the zero set
of an :class:`~.functions.ImplicitFunction` together with that function.  Each
cell is the image of its flat triangle under the projection along the gradient,
``P(y) = y + t(y) n(y)`` with ``n = ∇F/|∇F|`` at ``y`` and ``t`` the root of
``F(y + t n) = 0`` (:func:`projection`).  ``P`` depends on the point only, so
cells that share an edge share its image: the curved cells tile the surface
exactly and every integral is evaluated on the true surface through ``∂P/∂y``
(no geometric discretization error, as for the parametrized surfaces).

``double-torus`` (:func:`~.builders.double_torus_surface`) is the built-in genus-2 surface.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ...errors import DegenerateMeshError, MeshError
from ..mesh import topology
from ..shape import CellGeometry, Rebuild, Shape, rebuilt_finer
from .functions import ImplicitFunction

if TYPE_CHECKING:
    from ..mesh.triangle import TriangleMesh

__all__ = ["ImplicitSurface", "ProjectedCellMap", "projection"]

#: Points projected at a time (the Hessians are 72 bytes a point).
CHUNK = 32768


def projection(function: ImplicitFunction, y: np.ndarray, *, steps: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """``P(y)`` ``(N, 3)`` on ``{F = 0}`` along the gradient at ``y``, and ``∂P/∂y`` ``(N, 3, 3)``.

    With ``g = ∇F(y)``, ``n = g/|g|`` and ``x = y + t n``: ``∂n/∂y = (I − n nᵀ) ∇²F(y)/|g|``,
    and ``F(x) = 0`` gives ``∇t = −∇F(x)ᵀ (I + t ∂n/∂y) / (∇F(x)·n)``, so
    ``∂P/∂y = (I + t ∂n/∂y) + n ⊗ ∇t``.

    Raises
    ------
    MeshError
        Newton's iteration for ``t`` does not converge (a point far from the surface).
    """
    _, g, hess = function.derivatives(y, hessian=True)
    norm = np.linalg.norm(g, axis=1)
    n = g / norm[:, None]
    t = np.zeros(len(y))
    scale = 1.0 + float(np.abs(y).max())
    for _ in range(steps):
        f, gx = function.derivatives(y + t[:, None] * n)
        dt = f / np.einsum("ij,ij->i", gx, n)
        t -= dt
        if np.abs(dt).max() <= 1e-15 * scale:
            break
    else:
        raise MeshError(
            f"projection onto {function.name} does not converge (last step {np.abs(dt).max():.1e}): a cell is far "
            "from the surface, the mesh too coarse for its curvature; give a larger resolution or a smaller h"
        )
    x = y + t[:, None] * n
    gx = function.derivatives(x)[1]
    dn = (hess - n[:, :, None] * np.einsum("ni,nij->nj", n, hess)[:, None, :]) / norm[:, None, None]
    m = np.eye(3)[None] + t[:, None, None] * dn
    grad_t = -np.einsum("ni,nij->nj", gx, m) / np.einsum("ij,ij->i", gx, n)[:, None]
    return x, m + n[:, :, None] * grad_t[:, None, :]


class ProjectedCellMap:
    """Flat triangles ``y(ξ) = v₀ + Σ ξᵢ (vᵢ − v₀)`` mapped by :func:`projection` (the ``CellMap`` interface)."""

    is_affine = False
    ref_dim = 2
    space_dim = 3

    def __init__(self, function: ImplicitFunction, points: np.ndarray, cells: np.ndarray) -> None:
        v = np.asarray(points, dtype=np.float64)[np.asarray(cells)]
        self.function = function
        self.origin = v[:, 0]
        self.edges = (v[:, 1:] - v[:, :1]).transpose(0, 2, 1)  # (m, 3, 2)
        self.n_cells = len(v)

    def evaluate(self, ref_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(m, q, 3)`` and Jacobians ``(m, q, 3, 2)`` at ``ref_points`` ``(q, 2)``."""
        ref = np.asarray(ref_points, dtype=np.float64)
        m, q = self.n_cells, len(ref)
        y = (self.origin[:, None, :] + np.einsum("msd,qd->mqs", self.edges, ref)).reshape(-1, 3)
        x = np.empty_like(y)
        dp = np.empty((len(y), 3, 3))
        for i in range(0, len(y), CHUNK):
            x[i : i + CHUNK], dp[i : i + CHUNK] = projection(self.function, y[i : i + CHUNK])
        jac = np.einsum("mqij,mjd->mqid", dp.reshape(m, q, 3, 3), self.edges, optimize=True)
        return x.reshape(m, q, 3), jac


@dataclass(frozen=True, eq=False)
class ImplicitSurface(Shape):
    """A closed surface ``{F = 0}``: a mesh with vertices on it and the function that curves its cells.

    Attributes
    ----------
    function : ImplicitFunction
    points : (n, 3) array
        Vertices, on the surface.
    triangles : (m, 3) int array
    source : str
        Shape spec (provenance).
    notes : tuple of str
    """

    dim: ClassVar[int] = 2

    function: ImplicitFunction
    points: np.ndarray
    triangles: np.ndarray
    source: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=np.float64)
        triangles = np.sort(np.array(self.triangles, dtype=np.intp), axis=1)  # glued by vertex ids: ascending
        off = np.abs(self.function.value(points)).max()
        if not off < 1e-9 * (1 + np.abs(points).max()):
            raise MeshError(f"the vertices of an implicit surface must lie on it; one is off by F = {off:.1e}")
        points.setflags(write=False)
        triangles.setflags(write=False)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "triangles", triangles)

    @property
    def n_components(self) -> int:
        """Connected components of the mesh."""
        return topology.vertex_components(len(self.points), self.triangles)[0]

    @property
    def has_boundary(self) -> bool:
        """Whether some edge has one triangle only (never, for a mesh from :func:`implicit_mesh`)."""
        return len(topology.boundary_facets(self.triangles)) > 0

    @property
    def euler_characteristic(self) -> int:
        """``V − E + F`` of the mesh: the surface's χ."""
        return len(self.points) - len(topology.unique_edges(self.triangles)[0]) + len(self.triangles)

    def content_hash(self) -> str:
        """SHA-256 of the function's name, the vertices and the triangles."""
        h = hashlib.sha256(self.function.name.encode())
        h.update(np.ascontiguousarray(self.points).tobytes())
        h.update(np.ascontiguousarray(self.triangles, dtype=np.int64).tobytes())
        return h.hexdigest()

    def cell_geometry(self) -> CellGeometry:
        """The triangles, curved onto the surface by the projection, glued by vertex ids."""
        cell_map = ProjectedCellMap(self.function, self.points, self.triangles)
        return CellGeometry(self.triangles, len(self.points), cell_map=cell_map)

    def validate(self, *, allow_nonmanifold: bool = False) -> tuple[str, ...]:
        """Every cell's projection must be regular and keep the flat triangle's side at its centroid.

        Raises
        ------
        DegenerateMeshError
            A cell folds over or collapses on the surface: the mesh is too coarse for its curvature.
        """
        cell_map = ProjectedCellMap(self.function, self.points, self.triangles)
        _, jac = cell_map.evaluate(np.array([[1 / 3, 1 / 3]]))
        curved = np.cross(jac[:, 0, :, 0], jac[:, 0, :, 1])
        flat = np.cross(cell_map.edges[:, :, 0], cell_map.edges[:, :, 1])
        ratio = np.einsum("ij,ij->i", curved, flat) / np.einsum("ij,ij->i", flat, flat)
        bad = np.flatnonzero(~(ratio > 0.1))
        if len(bad):
            raise DegenerateMeshError(
                f"{len(bad)} cells of {self.source or self.function.name} fold or collapse when projected onto "
                "the surface: the mesh is too coarse for its curvature; give a larger resolution or a smaller h",
                cells=bad,
            )
        return ()

    def stacked_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """The vertices (on the surface) and the triangles."""
        return self.points, self.triangles

    def refinements(self, ratio: float, rebuild: Rebuild | None = None) -> Iterator[tuple[ImplicitSurface, str]]:
        """A built-in surface is meshed again with shorter edges; others are not refined."""
        if rebuild is not None:
            v = self.points[self.triangles]
            h = float(np.linalg.norm(v[:, 1] - v[:, 0], axis=1).mean())
            yield from rebuilt_finer(h * ratio, rebuild)

    def as_triangle_mesh(self) -> TriangleMesh:
        """The flat triangles through the vertices."""
        from ..mesh.triangle import TriangleMesh

        return TriangleMesh(self.points, self.triangles, source=self.source)
