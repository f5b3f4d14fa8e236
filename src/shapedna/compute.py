"""From a shape to its spectrum: load → check → discretize → solve → :class:`~shapedna.solve.Spectrum`.

:func:`compute_spectrum` reads top to bottom and asks the shape only what
:class:`~shapedna.geometry.Shape` declares; it never looks at the shape's type.
"""

from __future__ import annotations

import logging
import numbers
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ._options import UNSET, grouped
from ._version import __version__
from .fem.boundary import CLOSED_DIRICHLET_NOTE, dirichlet_free_dofs, restricted, with_boundary_zeros
from .fem.discretize import DiscretizationOptions, discretize
from .fem.dofmap import DofMap
from .fem.lagrange import MAX_DEGREE
from .geometry import Shape, load_shape
from .geometry.read_options import ReadOptions
from .progress import prefixed, report
from .solve import Spectrum, smallest_eigenpairs
from .solve.backends import estimate_factor_bytes
from .solve.components import smallest_eigenpairs_by_component
from .solve.eigen import EigenOptions
from .solve.memory import check_memory
from .solve.options import SolverOptions
from .solve.spectrum import BOUNDARY_CONDITIONS, EigenResult

__all__ = ["compute_spectrum"]

logger = logging.getLogger(__name__)

#: How far (relative) a degree-(p+1) eigenvalue may lie above the degree-p one before the estimates are
#: dropped: the eigensolver's accuracy, well above round-off.
ESTIMATE_SLACK = 1e-6


def compute_spectrum(
    shape: Shape | str | Path | tuple[np.ndarray, np.ndarray] | object,
    *,
    k: int = 50,
    degree: int = 1,
    bc: str = "neumann",
    vectors: bool = False,
    estimate_errors: bool = False,
    read: ReadOptions | None = None,
    discretization: DiscretizationOptions | None = None,
    solver: SolverOptions | None = None,
    h: float | None = UNSET,
    resolution: int | None = UNSET,
    repair: str | None = UNSET,
    allow_nonmanifold: bool = UNSET,
    backend: str = UNSET,
    check: str = UNSET,
    method: str = UNSET,
    seed: int = UNSET,
    quadrature_degree: int | None = UNSET,
    height_scale: float = UNSET,
    solid: bool = UNSET,
    weld: bool | str = UNSET,
    memory_limit: float | str | None = UNSET,
    unit: str | None = UNSET,
    heal: float | bool | None = UNSET,
    cad_time_limit: float | None = UNSET,
) -> Spectrum:
    """The ``k`` lowest Laplace–Beltrami eigenvalues of a surface or solid by FEM of degree ``degree``.

    Parameters
    ----------
    shape : Shape, path, shape spec, or in-memory mesh
        See :func:`shapedna.load_shape` (``(vertices, faces)`` arrays, ``trimesh``,
        ``lapy``, ``meshio`` and ``pyvista`` meshes are taken too).  A parametric surface
        is discretized on its parameter triangles with the integrals taken on the true surface.
    read, discretization, solver : optional
        The options in three groups: how to read (:class:`~shapedna.geometry.ReadOptions`: ``h``,
        ``resolution``, ``repair``, ``height_scale``, ``weld``, ``unit``, ``heal``, ``solid``,
        ``allow_nonmanifold``, ``cad_time_limit``), how to discretize (:class:`~shapedna.fem.DiscretizationOptions`:
        ``quadrature_degree``) and how to solve (:class:`~shapedna.solve.SolverOptions`: ``method``,
        ``backend``, ``check``, ``seed``, ``memory_limit``).  Each field is also a keyword of its own,
        described below; giving a keyword together with its group is a ``TypeError``.
    k : int
        Number of eigenvalues.
    degree : int
        Lagrange degree p (1–8); the error of smooth eigenvalues falls like h^(2p).
    bc : {"neumann", "dirichlet"}
        Boundary condition on the boundary.  Closed surfaces have no
        boundary, so both give the same problem there (a note says so).
    vectors : bool
        Also return B-orthonormal eigenvectors.
    h, resolution : optional
        Mesh size of built-in shapes.
    repair : {"drop-degenerate"}, optional
        Repair to apply on request; reported in ``Spectrum.notes``.
    allow_nonmanifold : bool
        Accept edges with more than two triangles.
    backend, check, method, seed
        Passed to :func:`shapedna.solve.smallest_eigenpairs`; ``method="auto"`` (default) factorizes
        unless the estimated Cholesky factor of a solid exceeds 12 GB (about 450k DOFs), then uses LOBPCG
        with AMG (extra ``amg``).
    quadrature_degree : int, optional
        Raise it for strongly curved maps (default 2p + 4 on curved triangles,
        2p + 2 on curved tetrahedra; exact 2p on flat cells).
    height_scale : float
        Height of an image's brightest pixel when ``shape`` is an image file.
    estimate_errors : bool
        Also solve with degree p + 1 on the same cells and set
        ``Spectrum.errors = λ(P_p) − λ(P_{p+1})`` (see :class:`Spectrum`).  This
        estimates the error of the discretized operator; for a triangle mesh
        that stands for a smooth surface it does not include the polyhedral
        approximation (small against the P1 error, not against P2/P3's).
    solid : bool
        Fingerprint the solid enclosed by the (closed) surface instead of the
        surface: it is tetrahedralized by TetGen with target edge length ``h``
        (see :func:`shapedna.geometry.meshing.tetrahedralize.enclosed_solid`; extra ``solid``).
    weld : bool or {"manifold", "all", "none"}
        Weld the coincident vertices of a mesh read from a file or memory where the weld closes a
        crack (default, ``True``/``"manifold"``; welds that would make the surface non-manifold are
        not made; both reported in ``Spectrum.notes``), every one (``"all"``), or none (``False``:
        the cut they make is kept; see :mod:`shapedna.geometry.mesh.weld`).  ``Spectrum.recipe`` records
        it, with every other reading option (see :meth:`shapedna.geometry.ReadOptions.recipe`).
    memory_limit : float or str, optional
        Bytes the computation may use (``8e9``, ``"8G"``; ``"inf"``: no check).  Default: the cgroup
        limit where there is one, else the available memory.  The memory of the assembly and the
        solve is estimated before either starts (:func:`shapedna.solve.memory.estimate_memory`).
    unit, heal : optional
        CAD models: the length unit (convert STEP/IGES coordinates to it, or state a BREP file's;
        recorded in ``Spectrum.notes``) and a healing/sewing tolerance (see
        :func:`shapedna.geometry.cad.read_cad`).  With ``solid=True`` a CAD model's volumes are
        meshed by gmsh with their boundary on the exact faces.
    cad_time_limit : float, optional
        CAD models: seconds OpenCASCADE may take to read the file in its child process (default
        300 s) before it counts as unreadable (:class:`~shapedna.errors.CadFileError`).

    Raises
    ------
    TypeError, ValueError
        A bad argument, before the shape is loaded.
    InsufficientMemoryError
        The estimated memory exceeds the limit; raised before assembling.
    """
    read = grouped(
        ReadOptions,
        read,
        _flat(h, resolution, repair, height_scale, weld, unit, heal, solid, allow_nonmanifold, cad_time_limit),
        name="read",
    )
    discretization = grouped(
        DiscretizationOptions, discretization, {"quadrature_degree": quadrature_degree}, name="discretization"
    )
    flat_solver = {"method": method, "backend": backend, "check": check, "seed": seed, "memory_limit": memory_limit}
    solver = grouped(SolverOptions, solver, flat_solver, name="solver")
    _check_options(
        k=k, degree=degree, bc=bc, estimate_errors=estimate_errors, solver=solver, discretization=discretization
    )
    t0 = time.perf_counter()
    report("reading")
    shape = load_shape(shape, read)
    notes = [*shape.notes, *shape.validate(allow_nonmanifold=read.allow_nonmanifold)]
    check_memory(
        shape.cell_geometry(),
        degree + 1 if estimate_errors else degree,
        k,
        quadrature_degree=discretization.quadrature_degree,
        method=solver.method,
        backend=solver.backend,
        limit=solver.memory_limit,
    )
    t1 = time.perf_counter()
    report("assembling")
    a, b, dofmap = discretize(shape, degree, quadrature_degree=discretization.quadrature_degree)
    measure = float(b.sum())
    t2 = time.perf_counter()
    notes += _resolution_note(shape, dofmap, measure, degree, k)
    if bc.lower() == "dirichlet" and not shape.has_boundary:
        notes.append(CLOSED_DIRICHLET_NOTE)
        logger.info(CLOSED_DIRICHLET_NOTE)
    free = dirichlet_free_dofs(dofmap, bc.lower(), shape.has_boundary)
    a, b = restricted(a, b, free)
    eigen = EigenOptions(method=solver.method, backend=solver.backend, check=solver.check, seed=solver.seed)

    def solve(a: sp.sparray, b: sp.sparray, k: int, *, vectors: bool) -> EigenResult:
        factor_bytes = estimate_factor_bytes(a.shape[0], shape.dim)
        return smallest_eigenpairs(a, b, k, eigen, vectors=vectors, factor_bytes=factor_bytes, dim=shape.dim)

    if shape.n_components > 1:  # one solve per component: no multiplicity beyond one component's
        result = smallest_eigenpairs_by_component(a, b, k, solve, vectors=vectors)
        notes.append(f"{shape.n_components} components: their eigenproblems solved one by one and merged")
    else:
        result = solve(a, b, k, vectors=vectors)
    vecs = result.eigenvectors
    if vecs is not None:
        vecs = with_boundary_zeros(vecs, free, dofmap.n_dofs)
    timings = {"load": t1 - t0, "assemble": t2 - t1, **result.info.timings}
    errors = None
    if estimate_errors:  # the same problem with degree p + 1 on the same cells
        t3 = time.perf_counter()
        report("error estimate")
        with prefixed("error estimate"):
            finer = compute_spectrum(
                shape,
                k=k,
                degree=degree + 1,
                bc=bc,
                read=ReadOptions(allow_nonmanifold=True),
                discretization=discretization,
                solver=solver,
            )
        errors, note = error_estimates(result.eigenvalues, finer.eigenvalues, degree)
        timings["error_estimate"] = time.perf_counter() - t3
        notes.append(note)
    return Spectrum(
        eigenvalues=result.eigenvalues,
        degree=degree,
        n_dofs=dofmap.n_dofs,
        boundary=bc.lower(),
        measure=measure,
        dim=shape.dim,
        has_boundary=shape.has_boundary,
        n_components=shape.n_components,
        eigenvectors=vecs,
        vertex_dofs=dofmap.vertex_dofs if vectors else None,
        solver=result.info,
        source=shape.source,
        source_hash=shape.content_hash(),
        notes=tuple(notes),
        timings=timings,
        version=__version__,
        errors=errors,
        recipe=read.recipe(),
        polyhedral=shape.polyhedral,
        corner_term=shape.corner_term,
    )


def error_estimates(coarse: np.ndarray, fine: np.ndarray, degree: int) -> tuple[np.ndarray | None, str]:
    """``e = λ(P_p) − λ(P_{p+1})`` and its note; ``None`` when the degree-(p+1) values are not below.

    Nested conforming spaces put every ``λ_i(P_{p+1})`` at or below ``λ_i(P_p)`` (min–max); one
    above by more than :data:`ESTIMATE_SLACK` (relative) means a solve missed an eigenvalue, and
    estimates that assume the order would bound nothing: they are dropped (the rule then gives the
    spectrum no verdict) and the note and a warning say why.  Within the slack they are 0.
    """
    coarse, fine = np.asarray(coarse, dtype=np.float64), np.asarray(fine, dtype=np.float64)
    e = coarse - fine
    # relative to each value, and to a thousandth of the largest for the zero modes (round-off about 0)
    scale = np.maximum(np.abs(coarse), 1e-3 * max(float(np.abs(coarse).max(initial=0.0)), 1e-300))
    worst = int(np.argmin(e / scale)) if len(e) else 0
    if len(e) and e[worst] < -ESTIMATE_SLACK * scale[worst]:
        note = (
            f"error estimate dropped: λ_{worst}(P{degree + 1}) = {fine[worst]:.10g} is above λ_{worst}(P{degree}) = "
            f"{coarse[worst]:.10g}, which nested spaces exclude (an eigenvalue missed by one solve?); without "
            "estimates the spectrum gets no same-shape verdict"
        )
        logger.warning("%s", note)
        return None, note
    return np.maximum(e, 0.0), f"error estimate: λ(P{degree}) − λ(P{degree + 1}) on the same cells"


def _flat(
    h: object,
    resolution: object,
    repair: object,
    height_scale: object,
    weld: object,
    unit: object,
    heal: object,
    solid: object,
    allow_nonmanifold: object,
    cad_time_limit: object,
) -> dict[str, object]:
    """The flat reading keywords of :func:`compute_spectrum` by their :class:`ReadOptions` names."""
    return {
        "h": h,
        "resolution": resolution,
        "repair": repair,
        "height_scale": height_scale,
        "weld": weld,
        "unit": unit,
        "heal": heal,
        "solid": solid,
        "allow_nonmanifold": allow_nonmanifold,
        "cad_time_limit": cad_time_limit,
    }


def _check_options(
    *,
    k: int,
    degree: int,
    bc: str,
    estimate_errors: bool,
    solver: SolverOptions,
    discretization: DiscretizationOptions,
) -> None:
    """Reject bad arguments before any work: TypeError for a wrong type, ValueError for a wrong value."""
    _check_integer("the number of eigenvalues k", k, low=1)
    _check_integer("degree", degree, low=1, high=MAX_DEGREE)
    _check_integer("seed", solver.seed, low=0)
    if discretization.quadrature_degree is not None:
        _check_integer("quadrature_degree", discretization.quadrature_degree, low=1)
    if not isinstance(bc, str):
        raise TypeError(f"boundary condition must be a string ({', '.join(BOUNDARY_CONDITIONS)}), got {bc!r}")
    if bc.lower() not in BOUNDARY_CONDITIONS:
        raise ValueError(f"boundary condition must be one of {', '.join(BOUNDARY_CONDITIONS)}, got {bc!r}")
    if estimate_errors and degree >= MAX_DEGREE:
        raise ValueError(f"error estimates solve with degree p + 1, so p must be below {MAX_DEGREE}")


def _check_integer(name: str, value: object, *, low: int, high: int | None = None) -> None:
    """``value`` must be an integer (not a bool, not a float or string) in ``[low, high]``."""
    if not isinstance(value, numbers.Integral) or isinstance(value, bool):
        raise TypeError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    if value < low or (high is not None and value > high):
        bounds = f"from {low} to {high}" if high is not None else f"at least {low}"
        raise ValueError(f"{name} must be {bounds}, got {value}")


#: Fewer degrees of freedom per wanted eigenvalue than this, and the higher eigenvalues are poor: said so.
DOFS_PER_EIGENVALUE = 10


def _resolution_note(shape: Shape, dofmap: DofMap, measure: float, degree: int, k: int) -> list[str]:
    """A note (and a logged warning) when the discretization has fewer than ~10 DOFs per wanted eigenvalue.

    The mesh size that would give that many is estimated from the mean cell size (equilateral triangles or
    regular tetrahedra of the same total measure): DOFs grow like ``h^-dim``.
    """
    n_dofs, wanted = dofmap.n_dofs, DOFS_PER_EIGENVALUE * k
    if n_dofs >= wanted or len(dofmap.cells) == 0 or not measure > 0:
        return []
    cell = measure / len(dofmap.cells)
    h = np.sqrt(4.0 * cell / np.sqrt(3.0)) if shape.dim == 2 else np.cbrt(6.0 * np.sqrt(2.0) * cell)
    finer = h * (n_dofs / wanted) ** (1.0 / shape.dim)
    note = (
        f"{n_dofs} degrees of freedom for k = {k} (fewer than {DOFS_PER_EIGENVALUE} per eigenvalue): the higher "
        f"eigenvalues are poor; a mesh size of about {finer:.3g} (now {h:.3g}; --h for built-in shapes, CAD models "
        f"and --solid) or a higher degree than P{degree} would give {DOFS_PER_EIGENVALUE} per eigenvalue"
    )
    logger.warning("%s: %s", shape.source or "shape", note)
    return [note]
