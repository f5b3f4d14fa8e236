"""Finite elements: quadrature, Lagrange elements, DOF maps, cell maps, assembly, discretization of a shape."""

from .assemble import assemble_laplace, local_matrices, metric
from .discretize import DiscretizationOptions, discretize, lagrange_dof_count, refine_for_eigenvalues
from .dofmap import DofMap, build_dofmap, build_dofmap_by_position
from .lagrange import LagrangeElement, lagrange_element
from .mapping import AffineSimplexMap, CellMap
from .quadrature import QuadratureRule, simplex_quadrature

__all__ = [
    "AffineSimplexMap",
    "CellMap",
    "DiscretizationOptions",
    "DofMap",
    "LagrangeElement",
    "QuadratureRule",
    "assemble_laplace",
    "build_dofmap",
    "build_dofmap_by_position",
    "discretize",
    "lagrange_dof_count",
    "lagrange_element",
    "local_matrices",
    "metric",
    "refine_for_eigenvalues",
    "simplex_quadrature",
]
