"""shapedna: Shape-DNA fingerprints from Laplace–Beltrami spectra computed by FEM.

Data flows one way: :mod:`shapedna.geometry` (what the shape is) →
:mod:`shapedna.fem` (how it is discretized) → :mod:`shapedna.solve` (the
eigenproblem) → fingerprints and the command line at the edge.
"""

from __future__ import annotations

import logging

from ._version import __version__
from .compute import compute_spectrum
from .errors import (
    DegenerateMeshError,
    EigenNoConvergence,
    MeshError,
    MeshFormatError,
    MissingDependencyError,
    NonManifoldError,
    ShapeDNAError,
)
from .geometry import TriangleMesh, load_shape, read_mesh, shape_from_spec
from .solve import Spectrum, smallest_eigenpairs

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "DegenerateMeshError",
    "EigenNoConvergence",
    "MeshError",
    "MeshFormatError",
    "MissingDependencyError",
    "NonManifoldError",
    "ShapeDNAError",
    "Spectrum",
    "TriangleMesh",
    "__version__",
    "compute_spectrum",
    "load_shape",
    "read_mesh",
    "shape_from_spec",
    "smallest_eigenpairs",
]
