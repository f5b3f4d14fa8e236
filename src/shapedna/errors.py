"""Exceptions raised by shapedna.

Every exception subclasses a builtin so that callers can catch broadly
(``except ValueError``) or precisely (``except DegenerateMeshError``).
The eigensolver's own failure, which carries the pairs that did converge, lives with the solver:
:class:`shapedna.solve.convergence.EigenNoConvergence` (also ``shapedna.EigenNoConvergence``).
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "CadFileError",
    "CadLibraryError",
    "CadTopologyError",
    "ClusterError",
    "DegenerateMeshError",
    "DuplicateCellError",
    "EmptyMeshError",
    "InsufficientMemoryError",
    "MeshError",
    "MeshFormatError",
    "MissingDependencyError",
    "NonConformingError",
    "NonManifoldError",
    "NotInStoreError",
    "NurbsError",
    "SelfIntersectionError",
    "ShapeDNAError",
    "ShapeFileNotFoundError",
    "ShapeSpecError",
    "SpectrumFormatError",
    "StoreError",
    "StoredSourceChangedError",
    "SurfaceNotClosedError",
    "UnsupportedFormatError",
    "UnsupportedShapeError",
    "failure_text",
]


class ShapeDNAError(Exception):
    """Base class of all shapedna errors."""


class MeshError(ShapeDNAError, ValueError):
    """A mesh is invalid for the requested computation."""


class EmptyMeshError(MeshError):
    """A mesh has no points or no cells."""


class MeshFormatError(MeshError):
    """A mesh file cannot be parsed."""


class DegenerateMeshError(MeshError):
    """A mesh contains cells of zero (or numerically zero) measure.

    Attributes
    ----------
    cells : numpy.ndarray
        Indices of the offending cells.
    """

    def __init__(self, message: str, cells: Any = None) -> None:
        super().__init__(message)
        self.cells = cells


class UnsupportedFormatError(MeshFormatError):
    """A file of a kind shapedna does not read (CAD models, point clouds, unknown suffixes)."""


class CadFileError(MeshFormatError):
    """A CAD file (STEP, IGES, BREP) that OpenCASCADE cannot read, or that holds no faces."""


class CadTopologyError(MeshError):
    """A CAD model whose faces cannot make one conforming surface or solid (free edges, non-conforming faces).

    Attributes
    ----------
    entities : list of (dim, tag)
        The offending B-Rep entities (gmsh's dimension and tag).
    """

    def __init__(self, message: str, entities: Any = None) -> None:
        super().__init__(message)
        self.entities = entities


class DuplicateCellError(MeshError):
    """A mesh lists the same cell (the same vertices) more than once.

    Attributes
    ----------
    cells : numpy.ndarray
        The repeated cells' indices, each with the index of its first occurrence, shape ``(n, 2)``.
    """

    def __init__(self, message: str, cells: Any = None) -> None:
        super().__init__(message)
        self.cells = cells


class NonManifoldError(MeshError):
    """A surface mesh has edges shared by more than two triangles.

    Attributes
    ----------
    edges : numpy.ndarray
        The offending edges as vertex pairs, shape ``(n, 2)``.
    """

    def __init__(self, message: str, edges: Any = None) -> None:
        super().__init__(message)
        self.edges = edges


class SurfaceNotClosedError(MeshError):
    """A surface that should enclose a solid has boundary edges (holes).

    Attributes
    ----------
    edges : numpy.ndarray
        The boundary edges as vertex pairs, shape ``(n, 2)``.
    """

    def __init__(self, message: str, edges: Any = None) -> None:
        super().__init__(message)
        self.edges = edges


class SelfIntersectionError(MeshError):
    """A surface that should enclose a solid intersects itself.

    Attributes
    ----------
    triangles : numpy.ndarray
        Pairs of intersecting triangles, shape ``(n, 2)``.
    """

    def __init__(self, message: str, triangles: Any = None) -> None:
        super().__init__(message)
        self.triangles = triangles


class NonConformingError(MeshError):
    """Patches meet along a curve without sharing their vertices there (a crack in the FEM space).

    Attributes
    ----------
    points : numpy.ndarray
        Surface points on the cracks, shape ``(n, 3)``.
    """

    def __init__(self, message: str, points: Any = None) -> None:
        super().__init__(message)
        self.points = points


class ShapeSpecError(ShapeDNAError, ValueError):
    """A built-in shape specification such as ``torus:R=2,r=1`` is malformed."""


class ShapeFileNotFoundError(ShapeDNAError, FileNotFoundError):
    """An input path names no shape file: it does not exist, or it is a folder."""


class UnsupportedShapeError(ShapeDNAError, TypeError):
    """An object that is neither a shape, a path, a shape spec nor an in-memory mesh shapedna can take."""


class NurbsError(ShapeDNAError, ValueError):
    """Inconsistent degrees, knots, control points or weights of a B-spline/NURBS patch."""


class SpectrumFormatError(ShapeDNAError, ValueError):
    """A spectrum file cannot be written or parsed."""


class InsufficientMemoryError(ShapeDNAError, MemoryError):
    """A computation would need more memory than the process may use; refused before the work.

    Attributes
    ----------
    estimate : float
        Bytes the computation would need (see :func:`shapedna.solve.memory.estimate_memory`).
    limit : float
        Bytes the process may use (the cgroup limit, available memory, or the ``memory_limit`` given).
    """

    def __init__(self, message: str, estimate: float = float("nan"), limit: float = float("nan")) -> None:
        super().__init__(message)
        self.estimate = estimate
        self.limit = limit


class MissingDependencyError(ShapeDNAError, ImportError):
    """An optional dependency is needed but not installed."""


class CadLibraryError(MissingDependencyError):
    """gmsh is installed but cannot load its system libraries (libGLU, X): the message names the packages."""


class StoreError(ShapeDNAError, OSError):
    """A store file cannot be used: damaged, truncated, not a shapedna store, read-only, or of a newer schema.

    The message names the file (and the row, for a damaged row) and what to do.
    """


class StoredSourceChangedError(ShapeDNAError, ValueError):
    """A stored shape's source no longer holds the shape that was stored (its content hash differs).

    Nothing computed from it again (a mesh map, ``identify --refine``) may stand for the stored spectrum.
    """


class ClusterError(ShapeDNAError, RuntimeError):
    """A Dask cluster cannot do the work: unreachable, other versions on the workers, workers that cannot read the
    inputs or run several threads, or the scheduler lost mid-run (a rerun resumes).

    The message is one line naming the problem and what to do.
    """


class NotInStoreError(ShapeDNAError, KeyError):
    """The store holds no shape with the requested id."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


def failure_text(err: BaseException) -> str:
    """The one-line text of a refusal or a failure (what the CLI prints and ``db add`` records)."""
    message = " ".join(str(err).split())
    if isinstance(err, SystemExit):
        return (
            f"a third-party library stopped the program (sys.exit({err.code!r})): the file is malformed or of a kind "
            "it cannot read; convert it to another format"
        )
    if isinstance(err, ShapeDNAError):  # ours say what to do (InsufficientMemoryError is a MemoryError too)
        return message or type(err).__name__
    if isinstance(err, MemoryError):
        return "out of memory: use a coarser mesh (--h/--resolution), a lower --degree or a smaller -k"
    if isinstance(err, ValueError | OSError | ImportError):
        return message or type(err).__name__
    return (
        f"unexpected {type(err).__name__}: {message} (a bug of shapedna: run with -vv for the traceback and report it)"
    )
