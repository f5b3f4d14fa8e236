"""shapedna: Shape-DNA fingerprints from Laplace–Beltrami spectra computed by FEM.

Data flows one way: :mod:`shapedna.geometry` (what the shape is) →
:mod:`shapedna.fem` (how it is discretized) → :mod:`shapedna.solve` (the
eigenproblem) → fingerprints and the command line at the edge.
"""

from __future__ import annotations

import logging

#: The package version (read by the build from here: pyproject's version is dynamic).
__version__ = "0.1.0"

from .errors import (
    DegenerateMeshError,
    EigenNoConvergence,
    MeshError,
    MeshFormatError,
    MissingDependencyError,
    NonManifoldError,
    ShapeDNAError,
)
from .geometry import TriangleMesh, read_mesh, shape_from_spec
from .pipeline import compute_spectrum, load_shape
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
