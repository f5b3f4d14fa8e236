"""Finite elements: quadrature, Lagrange elements, DOF maps, cell maps, assembly."""

from .assemble import assemble_laplace, local_matrices, metric
from .dofmap import DofMap, build_dofmap
from .lagrange import LagrangeElement, lagrange_element
from .mapping import AffineSimplexMap, CellMap
from .quadrature import QuadratureRule, simplex_quadrature

__all__ = [
    "AffineSimplexMap",
    "CellMap",
    "DofMap",
    "LagrangeElement",
    "QuadratureRule",
    "assemble_laplace",
    "build_dofmap",
    "lagrange_element",
    "local_matrices",
    "metric",
    "simplex_quadrature",
]
