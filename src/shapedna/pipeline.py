"""From a shape to its spectrum: load → discretize → assemble → solve."""

from __future__ import annotations

import hashlib
import logging
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from .errors import ShapeSpecError
from .fem import AffineSimplexMap, assemble_laplace, build_dofmap, lagrange_element
from .fem.dofmap import build_dofmap_by_position
from .fem.lagrange import MAX_DEGREE
from .fem.mapping import NodalCellMap, ParametricCellMap
from .geometry import TriangleMesh, read_mesh, remove_degenerate_triangles, shape_from_spec
from .geometry.conformity import check_conforming
from .geometry.curved import CurvedTetMesh
from .geometry.heightfield import IMAGE_SUFFIXES, height_field_surface, read_image
from .geometry.io import SHAPE_FILE_SUFFIXES
from .geometry.parametric import ParametricSolid, ParametricSurface
from .geometry.tetmesh import TetMesh
from .geometry.topology import coincident_labels, connected_components
from .solve import Spectrum, smallest_eigenpairs
from .solve.backends import estimate_factor_bytes
from .solve.spectrum import BOUNDARY_CONDITIONS

__all__ = ["DOFS_PER_EIGENVALUE", "REPAIRS", "compute_spectrum", "discretize", "enclosed_solid", "load_shape"]

logger = logging.getLogger(__name__)

REPAIRS = ("drop-degenerate",)
#: :func:`refine_for_eigenvalues` aims at this many DOFs per requested eigenvalue (P3: the upper
#: eigenvalues of a heat-trace fit are then accurate to ~1e-3).
DOFS_PER_EIGENVALUE = 20


def _version() -> str:
    from . import __version__

    return __version__


def load_shape(
    shape: TriangleMesh | TetMesh | ParametricSurface | str | Path,
    *,
    h: float | None = None,
    resolution: int | None = None,
    repair: str | None = None,
    height_scale: float = 0.1,
) -> TriangleMesh | TetMesh | ParametricSurface:
    """A shape from a mesh or surface object, a file path, or a built-in shape spec (``"torus:R=2,r=1"``).

    A string names a file if such a file exists, else a built-in shape.
    ``repair="drop-degenerate"`` removes zero-area triangles (and says so in
    the mesh's notes); without it they are an error.  An image file becomes
    the height field ``z = height_scale · luminance`` over ``[0, 1] × [0, aspect]``;
    a ``.json`` file is read as a NURBS patch.
    """
    if repair is not None and repair not in REPAIRS:
        raise ValueError(f"unknown repair {repair!r}; available: {', '.join(REPAIRS)}")
    if isinstance(shape, ParametricSurface | ParametricSolid | TetMesh | CurvedTetMesh):
        return shape
    if isinstance(shape, TriangleMesh):
        return _repaired(shape, repair)
    path = Path(shape)
    if path.is_file() and path.suffix.lower() in (".json", ".3dm"):
        from .geometry.nurbs import read_nurbs_patches

        patches = read_nurbs_patches(path)
        if h is None and resolution is None:
            h = max(max(p.side_lengths()) for p in patches) / 12
        parts = [p.to_surface(resolution, h=h) for p in patches]
        notes = tuple(n for part in parts for n in part.notes)
        return ParametricSurface(tuple(q for part in parts for q in part.patches), source=str(path), notes=notes)
    if path.is_file() and path.suffix.lower() in IMAGE_SUFFIXES:
        surface = height_field_surface(read_image(path), scale=height_scale, resolution=resolution, name=path.name)
        return ParametricSurface(surface.patches, source=str(path), notes=("image as height field, BT.601 luminance",))
    if path.is_file():
        return _repaired(read_mesh(path, allow_degenerate=repair == "drop-degenerate"), repair)
    text = str(shape)
    if text.lower().startswith("polygon:"):
        from .geometry.polygon import polygon_mesh, read_polygon

        file = Path(text.split(":", 1)[1])
        return polygon_mesh(read_polygon(file), h=h, resolution=resolution, name=f"polygon:{file}")
    if path.suffix.lower() in SHAPE_FILE_SUFFIXES or "/" in text:
        raise FileNotFoundError(f"mesh file not found: {text}")
    try:
        return shape_from_spec(text, h=h, resolution=resolution)
    except ShapeSpecError as err:
        raise ShapeSpecError(f"{text!r} is neither a mesh file nor a built-in shape: {err}") from None


def lagrange_dof_count(cells: np.ndarray, degree: int) -> int:
    """Number of degree-p Lagrange DOFs on the triangles ``cells`` (vertices, edges, faces)."""
    from .geometry.topology import unique_edges

    edges, _ = unique_edges(cells)
    return len(np.unique(cells)) + (degree - 1) * len(edges) + (degree - 1) * (degree - 2) // 2 * len(cells)


def refine_for_eigenvalues(
    source: str | Path,
    k: int,
    degree: int,
    *,
    dofs_per_eigenvalue: int = DOFS_PER_EIGENVALUE,
    repair: str | None = None,
    height_scale: float = 0.1,
) -> tuple[TriangleMesh | TetMesh | ParametricSurface, str | None]:
    """The shape ``source`` with about ``dofs_per_eigenvalue · k`` degree-p DOFs, and what was done.

    A mesh file is refined by midpoint subdivision (the same polyhedral
    surface, finer cells; at most 4 times); a built-in shape is rebuilt with a
    smaller ``h``.  A shape that is fine enough already, a solid or a
    non-triangle input comes back as loaded, with ``None``.
    """
    import math

    from .geometry.subdivision import midpoint_subdivision

    kw = {"repair": repair, "height_scale": height_scale}
    shape = load_shape(source, **kw)
    if not isinstance(shape, TriangleMesh | ParametricSurface):
        return shape, None
    target = dofs_per_eigenvalue * k

    def dofs(s) -> int:
        if isinstance(s, TriangleMesh):
            return lagrange_dof_count(s.cells, degree)
        return sum(lagrange_dof_count(p.cells, degree) for p in s.patches)

    n = dofs(shape)
    if n >= target:
        return shape, None
    if Path(source).is_file():  # a mesh file: same polyhedral surface, finer cells
        if not isinstance(shape, TriangleMesh):
            return shape, None
        levels = 0
        while dofs(shape) < target and levels < 4:
            shape, levels = midpoint_subdivision(shape), levels + 1
        return shape, f"midpoint subdivision ×{levels} ({dofs(shape)} P{degree} DOFs for k = {k})"
    # a built-in shape: DOFs grow like 1/h²; start from the default mesh's mean edge
    if isinstance(shape, TriangleMesh):
        h = shape.mean_edge_length
    else:
        h = math.sqrt((shape.exact_area or 1.0) / max(1, sum(len(p.cells) for p in shape.patches)))
    h *= math.sqrt(n / target)
    for _ in range(12):
        shape = load_shape(source, h=h, **kw)
        if dofs(shape) >= target:
            break
        h /= 1.2
    return shape, f"h = {h:.3g} ({dofs(shape)} P{degree} DOFs for k = {k})"


def _repaired(mesh: TriangleMesh | TetMesh, repair: str | None) -> TriangleMesh | TetMesh:
    """Apply the requested repair (only triangle meshes have one: dropping zero-area triangles)."""
    if repair == "drop-degenerate" and isinstance(mesh, TriangleMesh) and len(mesh.degenerate_triangles()):
        mesh, _ = remove_degenerate_triangles(mesh)
    return mesh


def enclosed_solid(shape: TriangleMesh | ParametricSurface, *, h: float | None = None) -> TetMesh:
    """The solid enclosed by a closed surface, tetrahedralized by TetGen (extra ``solid``).

    A parametric surface is first turned into the triangle mesh of its
    vertex images (glued where patches meet).  ``h`` is the target edge
    length inside (default: the surface's mean edge length); see
    :func:`shapedna.geometry.tetrahedralize.tetrahedralize`.
    """
    from .geometry.tetrahedralize import tetrahedralize

    if isinstance(shape, ParametricSurface):
        shape = _vertex_mesh(shape)
    if not isinstance(shape, TriangleMesh):
        raise ShapeSpecError(f"a solid can only be made from a closed surface, not from a {type(shape).__name__}")
    return tetrahedralize(shape, h=h)


def _vertex_mesh(surface: ParametricSurface) -> TriangleMesh:
    """Triangle mesh through the images of the parameter vertices, glued by position."""
    pts = np.vstack(surface.vertex_points())
    offsets = np.cumsum([0] + [len(p.uv) for p in surface.patches])
    tris = np.vstack([p.cells + o for p, o in zip(surface.patches, offsets, strict=False)])
    labels = coincident_labels(pts)
    _, first = np.unique(labels, return_index=True)
    tris = labels[tris]
    keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])  # collapsed at poles
    return TriangleMesh(pts[first], tris[keep], source=surface.source)


def discretize(
    shape: TriangleMesh | TetMesh | CurvedTetMesh | ParametricSurface | ParametricSolid,
    degree: int,
    *,
    quadrature_degree: int | None = None,
) -> tuple[sp.csr_array, sp.csr_array, object]:
    """Stiffness A, mass B and the DOF map of degree-``degree`` Lagrange elements on ``shape``.

    A triangle or tetrahedral mesh is used as the polyhedron it is (affine
    cells, topological DOF map); a parametric surface or solid through its
    maps (curved cells, DOFs glued by position).
    """
    element = lagrange_element(3 if isinstance(shape, TetMesh | CurvedTetMesh | ParametricSolid) else 2, degree)
    if isinstance(shape, CurvedTetMesh):
        # isoparametric: nodes of boundary faces moved onto the true surface, degree-p cells
        dofmap = build_dofmap(shape.mesh.n_points, shape.mesh.cells, element)
        straight, _ = AffineSimplexMap(shape.mesh.points, dofmap.cells).evaluate(element.nodes)
        nodes = np.empty((dofmap.n_dofs, 3))
        nodes[dofmap.cell_dofs] = straight
        nodes[dofmap.boundary_dofs] = shape.project(nodes[dofmap.boundary_dofs])
        cell_map = NodalCellMap(nodes[dofmap.cell_dofs], element)
    elif isinstance(shape, ParametricSurface | ParametricSolid):
        offsets = np.cumsum([0] + [len(p.uv) for p in shape.patches])
        cell_map = ParametricCellMap([(p.uv, p.cells, p.surface) for p in shape.patches])
        nodes, _ = cell_map.evaluate(element.nodes)
        vertex_ids = np.vstack([p.cells + o for p, o in zip(shape.patches, offsets, strict=False)])
        dofmap = build_dofmap_by_position(nodes, element, vertex_ids=vertex_ids)
    else:
        dofmap = build_dofmap(shape.n_points, shape.cells, element)
        cell_map = AffineSimplexMap(shape.points, dofmap.cells)
    a, b = assemble_laplace(element, dofmap, cell_map, quadrature_degree=quadrature_degree)
    return a, b, dofmap


def _dof_components(cell_dofs: np.ndarray, n_dofs: int) -> int:
    rows = np.repeat(cell_dofs[:, 0], cell_dofs.shape[1] - 1)
    graph = sp.coo_array((np.ones(len(rows), dtype=np.int8), (rows, cell_dofs[:, 1:].ravel())), shape=(n_dofs, n_dofs))
    return int(connected_components(graph, directed=False)[0])


def _geometry_hash(mesh: TriangleMesh | TetMesh) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.points).tobytes())
    h.update(np.ascontiguousarray(mesh.cells, dtype=np.int64).tobytes())
    return h.hexdigest()


def compute_spectrum(
    shape: TriangleMesh | TetMesh | ParametricSurface | str | Path,
    *,
    k: int = 50,
    degree: int = 1,
    bc: str = "neumann",
    vectors: bool = False,
    h: float | None = None,
    resolution: int | None = None,
    repair: str | None = None,
    allow_nonmanifold: bool = False,
    backend: str = "auto",
    check: str = "auto",
    method: str = "auto",
    seed: int = 0,
    quadrature_degree: int | None = None,
    height_scale: float = 0.1,
    estimate_errors: bool = False,
    solid: bool = False,
) -> Spectrum:
    """The ``k`` lowest Laplace–Beltrami eigenvalues of a surface by FEM of degree ``degree``.

    Parameters
    ----------
    shape : TriangleMesh, ParametricSurface, path, or shape spec
        See :func:`load_shape`.  A parametric surface is discretized on its
        parameter triangles with the integrals taken on the true surface.
    k : int
        Number of eigenvalues.
    degree : int
        Lagrange degree p (1–8); the error of smooth eigenvalues falls like h^(2p).
    bc : {"neumann", "dirichlet"}
        Boundary condition on the boundary edges.  Closed surfaces have no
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
        (see :func:`enclosed_solid`; extra ``solid``).
    """
    if estimate_errors and degree >= MAX_DEGREE:
        raise ValueError(f"error estimates solve with degree p + 1, so p must be below {MAX_DEGREE}")
    bc = bc.lower()
    if bc not in BOUNDARY_CONDITIONS:
        raise ValueError(f"boundary condition must be one of {', '.join(BOUNDARY_CONDITIONS)}, got {bc!r}")
    t0 = time.perf_counter()
    shape = load_shape(shape, h=h, resolution=resolution, repair=repair, height_scale=height_scale)
    if solid and not isinstance(shape, TetMesh | CurvedTetMesh | ParametricSolid):
        shape = enclosed_solid(shape, h=h)
    notes = list(shape.notes)
    if isinstance(shape, ParametricSurface):
        check_conforming(shape)  # patches meeting without shared vertices would leave a slit
    if isinstance(shape, TriangleMesh):
        if not allow_nonmanifold:
            shape.check_manifold_edges()
        if len(shape.nonmanifold_vertices):
            notes.append(f"{len(shape.nonmanifold_vertices)} non-manifold (bow-tie) vertices")
            logger.warning("%s: %s", shape.source, notes[-1])
    t1 = time.perf_counter()
    a, b, dofmap = discretize(shape, degree, quadrature_degree=quadrature_degree)
    measure = float(b.sum())
    if isinstance(shape, TriangleMesh | TetMesh):
        n_components, source_hash = shape.n_components, _geometry_hash(shape)
    elif isinstance(shape, CurvedTetMesh):
        n_components = shape.n_components
        source_hash = hashlib.sha256((_geometry_hash(shape.mesh) + shape.name).encode()).hexdigest()
    else:
        n_components, source_hash = _dof_components(dofmap.cell_dofs, dofmap.n_dofs), shape.content_hash()
    t2 = time.perf_counter()
    has_boundary = dofmap.n_boundary_facets > 0
    free = None
    if bc == "dirichlet":
        if has_boundary:
            free = np.setdiff1d(np.arange(dofmap.n_dofs), dofmap.boundary_dofs)
            a, b = a[free][:, free], b[free][:, free]
        else:
            notes.append("closed surface: no boundary, so Dirichlet is the same problem as Neumann")
            logger.info(notes[-1])
    dim = 3 if isinstance(shape, TetMesh | CurvedTetMesh | ParametricSolid) else 2
    result = smallest_eigenpairs(
        a,
        b,
        k,
        method=method,
        vectors=vectors,
        backend=backend,
        check=check,
        seed=seed,
        factor_bytes=estimate_factor_bytes(a.shape[0], dim),
    )
    vecs = result.eigenvectors
    if vecs is not None and free is not None:
        full = np.zeros((dofmap.n_dofs, vecs.shape[1]))
        full[free] = vecs
        vecs = full
    timings = {"load": t1 - t0, "assemble": t2 - t1, **result.info.timings}
    errors = None
    if estimate_errors:
        t3 = time.perf_counter()
        finer = compute_spectrum(
            shape,
            k=k,
            degree=degree + 1,
            bc=bc,
            allow_nonmanifold=True,
            backend=backend,
            check=check,
            method=method,
            seed=seed,
            quadrature_degree=quadrature_degree,
        )
        errors = np.maximum(result.eigenvalues - finer.eigenvalues, 0.0)
        timings["error_estimate"] = time.perf_counter() - t3
        notes.append(f"error estimate: λ(P{degree}) − λ(P{degree + 1}) on the same cells")
    return Spectrum(
        eigenvalues=result.eigenvalues,
        degree=degree,
        n_dofs=dofmap.n_dofs,
        boundary=bc,
        measure=measure,
        dim=dim,
        has_boundary=has_boundary,
        n_components=n_components,
        eigenvectors=vecs,
        vertex_dofs=dofmap.vertex_dofs if vectors else None,
        solver=result.info,
        source=shape.source,
        source_hash=source_hash,
        notes=tuple(notes),
        timings=timings,
        version=_version(),
        errors=errors,
    )
