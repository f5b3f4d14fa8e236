"""From a shape to its discrete eigenproblem: the stiffness and mass matrices of Lagrange elements.

:func:`discretize` asks the shape only for its :class:`~shapedna.geometry.CellGeometry`
(cells, evaluator, gluing) — never for its type — and builds the element,
the DOF map and the cell map from it.  :func:`refine_for_eigenvalues` makes a
shape fine enough for a number of eigenvalues through the shape's own
:meth:`~shapedna.geometry.Shape.refinements`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ..geometry import CellGeometry, Shape, load_shape
from ..geometry.mesh.topology import unique_edges
from ..geometry.read_options import ReadOptions
from .assemble import assemble_laplace
from .dofmap import DofMap, build_dofmap, build_dofmap_by_position
from .lagrange import LagrangeElement, lagrange_element
from .mapping import AffineSimplexMap, CellMap, NodalCellMap

__all__ = ["DOFS_PER_EIGENVALUE", "DiscretizationOptions", "discretize", "lagrange_dof_count", "refine_for_eigenvalues"]

#: :func:`refine_for_eigenvalues` aims at this many DOFs per requested eigenvalue (P3: the upper
#: eigenvalues of a heat-trace fit are then accurate to ~1e-3).
DOFS_PER_EIGENVALUE = 20


@dataclass(frozen=True)
class DiscretizationOptions:
    """How ``compute_spectrum`` discretizes (``compute_spectrum(discretization=...)``).

    Attributes
    ----------
    quadrature_degree : int, optional
        Exactness of the cell quadrature; default 2p on flat cells (exact), 2p + 4 on curved
        triangles and 2p + 2 on curved tetrahedra (see :func:`~shapedna.fem.assemble.assemble_laplace`).
        Raise it for strongly curved maps.
    """

    quadrature_degree: int | None = None


def discretize(
    shape: Shape, degree: int, *, quadrature_degree: int | None = None
) -> tuple[sp.csr_array, sp.csr_array, DofMap]:
    """Stiffness A, mass B and the DOF map of degree-``degree`` Lagrange elements on ``shape``.

    Straight cells glued by vertex numbers (meshes) get a topological DOF map
    and affine cell maps; curved cells glued by position (parametrized
    surfaces and solids) the shape's own cell map and a DOF map that glues
    coincident nodes; a boundary projection makes the cells isoparametric.
    """
    geometry = shape.cell_geometry()
    element = lagrange_element(geometry.ref_dim, degree)
    dofmap, cell_map = _dofs_and_cells(geometry, element)
    a, b = assemble_laplace(element, dofmap, cell_map, quadrature_degree=quadrature_degree)
    return a, b, dofmap


def _dofs_and_cells(geometry: CellGeometry, element: LagrangeElement) -> tuple[DofMap, CellMap]:
    """The DOF map and the cell map of ``element`` on the cells of ``geometry``."""
    if geometry.glue_by_position:
        nodes, _ = geometry.cell_map.evaluate(element.nodes)
        return build_dofmap_by_position(nodes, element, vertex_ids=geometry.cells), geometry.cell_map
    dofmap = build_dofmap(geometry.n_vertices, geometry.cells, element, edges=geometry.edges)
    if geometry.cell_map is not None and np.any(np.diff(geometry.cells, axis=1) <= 0):
        raise ValueError(
            "curved cells glued by vertex numbers must list their vertices in ascending order "
            "(the order that orients the degrees of freedom); sort each cell and evaluate its map in that order"
        )
    cell_map = geometry.cell_map or AffineSimplexMap(geometry.points, dofmap.cells)  # sorted cells orient the DOFs
    if geometry.boundary_projection is None:
        return dofmap, cell_map
    # isoparametric: the nodes of boundary facets moved onto the true boundary, degree-p cells
    straight, _ = cell_map.evaluate(element.nodes)
    nodes = np.empty((dofmap.n_dofs, 3))
    nodes[dofmap.cell_dofs] = straight
    nodes[dofmap.boundary_dofs] = geometry.boundary_projection(nodes[dofmap.boundary_dofs])
    return dofmap, NodalCellMap(nodes[dofmap.cell_dofs], element)


def lagrange_dof_count(cells: np.ndarray, degree: int) -> int:
    """Number of degree-p Lagrange DOFs on the triangles ``cells`` (vertices, edges, faces), before gluing."""
    edges, _ = unique_edges(cells)
    return len(np.unique(cells)) + (degree - 1) * len(edges) + (degree - 1) * (degree - 2) // 2 * len(cells)


def refine_for_eigenvalues(
    shape: Shape,
    k: int,
    degree: int,
    *,
    options: ReadOptions | None = None,
    spec: str | None = None,
    dofs_per_eigenvalue: int = DOFS_PER_EIGENVALUE,
) -> tuple[Shape, str | None]:
    """``shape`` with about ``dofs_per_eigenvalue · k`` degree-p DOFs, and what was done.

    A mesh is refined by midpoint subdivision (the same polyhedral surface, finer cells; at
    most 4 times); a built-in shape is rebuilt from ``spec`` — the spec it was loaded from, as the
    user gave it (its ``source`` pins the resolution) — with a smaller ``h`` and the other reading
    ``options`` (see :meth:`~shapedna.geometry.Shape.refinements`); without ``spec`` it is not rebuilt.
    A shape that is fine enough already, a solid or a shape that cannot be refined comes back
    as it is, with ``None``.
    """
    options = options or ReadOptions()
    target = dofs_per_eigenvalue * k

    def dofs(s: Shape) -> int:
        return lagrange_dof_count(s.cell_geometry().cells, degree)

    if shape.dim != 2:
        return shape, None
    n = dofs(shape)
    if n >= target:
        return shape, None
    rebuild = None
    if spec is not None and not Path(spec).is_file():
        rebuild = lambda h: load_shape(spec, options.replace(h=h))  # noqa: E731
    refined = None
    for refined, how in shape.refinements(math.sqrt(n / target), rebuild):  # noqa: B007 (the last one is kept)
        if dofs(refined) >= target:
            break
    if refined is None:
        return shape, None
    return refined, f"{how} ({dofs(refined)} P{degree} DOFs for k = {k})"
