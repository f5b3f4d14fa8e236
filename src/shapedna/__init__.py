"""shapedna: Shape-DNA fingerprints from Laplace–Beltrami spectra computed by FEM.

Data flows one way: :mod:`shapedna.geometry` (what the shape is) →
:mod:`shapedna.fem` (how it is discretized) → :mod:`shapedna.solve` (the
eigenproblem) → fingerprints and the command line at the edge.
"""

from __future__ import annotations

import logging as _logging

from ._lazy import lazy_getattr
from ._version import __version__

_logging.getLogger(__name__).addHandler(_logging.NullHandler())

#: Public names and the module each comes from, imported on first use (``import shapedna`` stays cheap:
#: ``shapedna --version`` loads no NumPy).
_LAZY = {
    "compute_spectrum": ".compute",
    "DegenerateMeshError": ".errors",
    "EigenNoConvergence": ".solve.convergence",
    "MeshError": ".errors",
    "MeshFormatError": ".errors",
    "MissingDependencyError": ".errors",
    "NonManifoldError": ".errors",
    "ShapeDNAError": ".errors",
    "TriangleMesh": ".geometry",
    "ReadOptions": ".geometry",
    "DiscretizationOptions": ".fem",
    "SolverOptions": ".solve",
    "load_shape": ".geometry",
    "read_mesh": ".geometry",
    "shape_from_spec": ".geometry",
    "Spectrum": ".solve",
    "read_spectrum": ".solve.spectrum_io",
    "write_spectrum": ".solve.spectrum_io",
    "smallest_eigenpairs": ".solve",
}

__all__ = [
    "DegenerateMeshError",
    "DiscretizationOptions",
    "EigenNoConvergence",
    "MeshError",
    "MeshFormatError",
    "MissingDependencyError",
    "NonManifoldError",
    "ReadOptions",
    "ShapeDNAError",
    "SolverOptions",
    "Spectrum",
    "TriangleMesh",
    "__version__",
    "compute_spectrum",
    "load_shape",
    "read_mesh",
    "read_spectrum",
    "shape_from_spec",
    "smallest_eigenpairs",
    "write_spectrum",
]


__getattr__ = lazy_getattr(__name__, _LAZY, globals())


def __dir__() -> list[str]:
    return sorted({*__all__, "__version__"})  # what the package means to export (no "annotations")
