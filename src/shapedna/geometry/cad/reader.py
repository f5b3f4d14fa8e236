"""Reading CAD models with gmsh: the faces as exact patches (:class:`CadSurface`), or the volumes (:class:`CadSolid`).

:func:`read_cad` imports the file through OpenCASCADE, meshes the faces'
parameter domains with gmsh (largest element size ``h``; default a tenth of
the square root of the faces' area, which moves and scales with the part),
and builds one :class:`~.faces.FacePatch` per face, vertices numbered by
gmsh's node tags so that faces sharing a B-Rep edge share their nodes.
:func:`read_cad_solid` meshes the volumes with second-order tetrahedra whose
boundary nodes gmsh places on the faces.

Checks (one-line :class:`~shapedna.errors.CadTopologyError`): a volume whose
boundary has free edges (faces not sewn) and faces that meet without sharing
their edges (coincident free edges: a part exported face by face).  Healing
and sewing happen only when ``heal`` (a tolerance) is given, and are noted.
Units: a STEP/IGES file's declared unit is recorded in the notes
(``length unit: mm (declared in the file)``); ``unit`` converts STEP/IGES
coordinates to that unit, or states the unit of a BREP file.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from types import ModuleType

import numpy as np

from ...errors import CadFileError, CadTopologyError, SurfaceNotClosedError
from .faces import face_patch
from .session import gmsh_session, import_model
from .shape import CadSolid, CadSource, CadSurface, file_digest
from .units import UNIT_NOTE, canonical_unit, file_unit, occ_unit

__all__ = ["read_cad", "read_cad_solid"]

logger = logging.getLogger(__name__)

#: gmsh's element type of 10-node tetrahedra.
GMSH_TET10 = 11


def _units(path: Path, unit: str | None) -> tuple[str, str]:
    """OpenCASCADE's target unit and the note on the unit."""
    declared = file_unit(path)
    brep = path.suffix.lower() in (".brep", ".brp")
    # STEP and IGES always get an explicit target: OpenCASCADE keeps the last one set for the whole process,
    # so "none" would read a file in whatever unit an earlier file asked for.  Without a declared unit it
    # reads the numbers as millimetres, so "MM" leaves them as they are.
    raw = "" if brep else occ_unit("mm")
    if unit is None:
        if declared is not None:
            return occ_unit(declared), f"{UNIT_NOTE}{declared} (declared in the file)"
        kind = "BREP files carry none" if brep else "the file declares none"
        return raw, f"{UNIT_NOTE}unknown ({kind}; state it with --unit)"
    name = canonical_unit(unit)
    if brep or declared is None:
        return raw, f"{UNIT_NOTE}{name} (stated with --unit)"
    if declared == name:
        return occ_unit(name), f"{UNIT_NOTE}{name} (declared in the file)"
    return occ_unit(name), f"{UNIT_NOTE}{name} (converted from {declared}, the file's unit)"


def _mesh_options(gmsh: ModuleType, h: float, order: int = 1) -> None:
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)  # h alone sets the size (files carry none we want)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MinimumCirclePoints", 8)
    gmsh.option.setNumber("Mesh.MinimumCurvePoints", 3)
    gmsh.option.setNumber("Mesh.ElementOrder", order)
    gmsh.option.setNumber("Mesh.SecondOrderLinear", 0)


def _generate(gmsh: ModuleType, dim: int, path: Path) -> None:
    """gmsh's mesh of dimension ``dim``; its failure (a bare Exception) as one typed line naming the file."""
    try:
        gmsh.model.mesh.generate(dim)
    except Exception as err:
        text = " ".join(str(err).split()) or "no message"
        raise CadTopologyError(f"{path}: gmsh cannot mesh its {'faces' if dim == 2 else 'volumes'} ({text})") from None


def _size(gmsh: ModuleType) -> float:
    x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(-1, -1)
    return float(np.linalg.norm([x1 - x0, y1 - y0, z1 - z0]))


def _prepare(path: Path, unit: str | None, heal: float | None, h: float | None, gmsh: ModuleType, why: str = ""):
    if heal is not None and not heal > 0:
        raise ValueError(f"the healing tolerance (--heal) must be positive, got {heal}")
    if h is not None and not h > 0:
        raise ValueError(f"mesh size h must be positive, got {h}")
    target, unit_note = _units(path, unit)
    notes = import_model(gmsh, path, target_unit=target, heal=heal)
    if why:
        notes.append(why)
    scale = _size(gmsh)
    area = sum(gmsh.model.occ.getMass(2, f) for _, f in gmsh.model.getEntities(2))
    # invariant under moves, like the part's spectrum; 3 digits, so that round-off does not change the mesh
    if not area > 0:
        raise CadTopologyError(f"{path}: its faces have no area{' after healing' if heal is not None else ''}")
    h_given = h is not None
    h = float(h) if h is not None else float(f"{math.sqrt(area) / 10:.3g}")
    if not h > 0:
        raise ValueError(f"mesh size h must be positive, got {h}")
    _check_sewn(gmsh, path, scale)
    source = CadSource(
        path,
        file_digest(path),
        target_unit=target,
        heal=heal,
        h=h,
        unit=unit,
        h_given=h_given,
        readers=(read_cad, read_cad_solid),
    )
    return source, [unit_note, *notes], scale


def _check_sewn(gmsh: ModuleType, path: Path, scale: float) -> None:
    """Volumes whose boundary has free B-Rep edges (faces not sewn into a closed shell) are an error."""
    for _, vol in gmsh.model.getEntities(3):
        faces = [abs(t) for _, t in gmsh.model.getBoundary([(3, vol)], combined=False, oriented=False)]
        uses: dict[int, int] = {}
        for f in faces:
            for _, c in gmsh.model.getBoundary([(2, f)], combined=False, oriented=False):
                uses[abs(c)] = uses.get(abs(c), 0) + 1
        free = [c for c, n in uses.items() if n == 1 and not _degenerate(gmsh, c, scale)]
        if free:
            err = CadTopologyError(
                f"{path}: volume {vol} is not closed: {len(free)} free B-Rep edges (faces not sewn, first: edge "
                f"{free[0]}); sew it with --heal TOLERANCE",
                entities=[(1, c) for c in free],
            )
            err.unsewn_scale = scale
            raise err


def _degenerate(gmsh: ModuleType, curve: int, scale: float) -> bool:
    """Whether a B-Rep edge is a single point (a pole, an apex)."""
    (tmin,), (tmax,) = gmsh.model.getParametrizationBounds(1, curve)
    pts = np.asarray(gmsh.model.getValue(1, curve, np.linspace(tmin, tmax, 5))).reshape(-1, 3)
    return bool(np.ptp(pts, axis=0).max() <= 1e-12 * scale)


def _node_table(gmsh: ModuleType) -> tuple[np.ndarray, np.ndarray]:
    """All nodes' positions indexed by tag (NaN where no node) and the tags used."""
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    tags = np.asarray(tags, dtype=np.int64)
    table = np.full((int(tags.max()) + 1, 3), np.nan)
    table[tags] = np.asarray(xyz).reshape(-1, 3)
    return table, tags


def read_cad(
    path: str | Path, *, h: float | None = None, unit: str | None = None, heal: float | bool | None = None
) -> CadSurface:
    """The faces of the CAD model in ``path`` (STEP, IGES, BREP) as one exact surface.

    Parameters
    ----------
    path : path
    h : float, optional
        Largest mesh size (default: a tenth of the square root of the faces' area).
    unit : str, optional
        Convert STEP/IGES coordinates to this unit, or state a BREP file's unit (``mm``, ``m``, ``inch``, …).
    heal : float, False or None
        A tolerance: heal and sew the shape with it first (changes the geometry; noted).  ``None``
        (default): read as it is, and if its faces are not sewn (volumes with free edges, faces that
        meet without sharing their edges — IGES files carry no topology) sew them at the tolerance
        the file states (:func:`~.units.file_tolerance`), or 10⁻⁶ of the bounding-box diagonal where
        it states none, and say so.  ``False``: never sew, refuse such a file.

    Raises
    ------
    CadFileError
        The file cannot be read or holds no faces.
    CadTopologyError
        A volume with free edges, or faces that meet without sharing their edges (``heal=False``, or still
        after sewing).
    """
    return _sewn_if_needed(_read_surface, Path(path), h, unit, heal)


def _sewn_if_needed(read, path: Path, h: float | None, unit: str | None, heal: float | bool | None):
    """``read`` as the file is; if its faces are not sewn and ``heal`` is None, again sewn at the file's tolerance.

    gmsh's own failures (a bare ``Exception`` with its last message, from any call) become a
    :class:`CadFileError` with gmsh's words and what to do.
    """
    try:
        return _sewn(read, path, h, unit, heal)
    except Exception as err:
        if type(err) is not Exception:  # ours, typed, or a Python error: as it is
            raise
        words = " ".join(str(err).split()) or "no message"
        raise CadFileError(
            f"{path}: gmsh failed on this model ({words}): it may be damaged or use a construct OpenCASCADE cannot "
            "handle; export it again from the CAD system, or try --heal TOLERANCE"
        ) from None


def _sewn(read, path: Path, h: float | None, unit: str | None, heal: float | bool | None):
    if heal is False or heal is not None:
        return read(path, h, unit, None if heal is False else heal, "")
    try:
        return read(path, h, unit, None, "")
    except CadTopologyError as err:
        scale = getattr(err, "unsewn_scale", None)
        if scale is None:
            raise
    from .units import file_tolerance, file_unit, in_unit

    stated = file_tolerance(path)
    target, _ = _units(path, unit)
    declared = file_unit(path)
    if stated is not None and declared is not None:
        tol = in_unit(stated, declared, target)
        why = f"the tolerance the file states, {stated:g} {declared}"
    elif stated is not None:
        tol, why = stated, f"the tolerance the file states ({stated:g}, in its own unit)"
    else:
        tol, why = 1e-6 * scale, "10⁻⁶ of the bounding-box diagonal: the file states no tolerance"
    logger.warning("%s: its faces are not sewn; sewing them with tolerance %g (%s)", path, tol, why)
    return read(path, h, unit, tol, f"its faces were not sewn: sewn with tolerance {tol:g} ({why}); --no-heal refuses")


def _read_surface(path: Path, h: float | None, unit: str | None, heal: float | None, why: str) -> CadSurface:
    with gmsh_session() as gmsh:
        source, notes, scale = _prepare(path, unit, heal, h, gmsh, why)
        _mesh_options(gmsh, source.h)
        _generate(gmsh, 2, path)
        table, _ = _node_table(gmsh)
        faces = [t for _, t in gmsh.model.getEntities(2)]
        used = np.unique(
            np.concatenate([np.asarray(gmsh.model.mesh.getElements(2, f)[2][0], dtype=np.int64) for f in faces])
        )
        vertex_of = np.full(len(table), -1, dtype=np.int64)
        vertex_of[used] = np.arange(len(used))
        patches = tuple(face_patch(gmsh, f, vertex_of, scale, table) for f in faces)
        area = sum(gmsh.model.occ.getMass(2, f) for f in faces)
        n_bodies = len(gmsh.model.getEntities(3)) or 1
    points = table[used]
    shape = CadSurface(
        source,
        patches,
        points,
        float(area),
        n_bodies=n_bodies,
        source=str(path),
        notes=(*notes, f"CAD model: {len(patches)} B-Rep faces, meshed by gmsh with h = {source.h:.3g}"),
    )
    _check_conforming(shape, scale, path)
    logger.info("read %s: %d faces, %d triangles", path, len(patches), len(shape.stacked_mesh()[1]))
    return shape


def _check_conforming(shape: CadSurface, scale: float, path: Path) -> None:
    """Faces that meet along free edges without sharing them (coincident free-edge nodes) are an error."""
    from scipy.spatial import cKDTree

    from ..mesh import topology

    points, cells = shape.stacked_mesh()
    free = topology.boundary_facets(cells)
    if not len(free):
        return
    ids = np.unique(free)
    pairs = cKDTree(points[ids]).query_pairs(1e-7 * scale, output_type="ndarray")
    if len(pairs):
        where = points[ids[pairs[0, 0]]]
        err = CadTopologyError(
            f"{path}: faces meet without sharing their B-Rep edges ({len(pairs)} coincident boundary nodes, first "
            f"at {np.array2string(where, precision=4)}); sew the faces with --heal TOLERANCE (without --no-heal, "
            "they are sewn at the tolerance the file states)",
        )
        err.unsewn_scale = scale
        raise err


def read_cad_solid(
    path: str | Path, *, h: float | None = None, unit: str | None = None, heal: float | bool | None = None
) -> CadSolid:
    """The volumes of the CAD model in ``path`` as quadratic tetrahedra with boundary nodes on the faces.

    Same parameters as :func:`read_cad` (unsewn faces are sewn alike).

    Raises
    ------
    SurfaceNotClosedError
        The model has no volume (only faces or shells).
    """
    return _sewn_if_needed(_read_solid_sized, Path(path), h, unit, heal)


def _read_solid(path: Path, h: float | None, unit: str | None, heal: float | None, why: str) -> CadSolid:
    with gmsh_session() as gmsh:
        source, notes, _ = _prepare(path, unit, heal, h, gmsh, why)
        if not gmsh.model.getEntities(3):
            raise SurfaceNotClosedError(f"{path} holds no solid (only faces or open shells): --solid needs a volume")
        _mesh_options(gmsh, source.h, order=2)
        try:
            _generate(gmsh, 3, path)
        except CadTopologyError as err:
            err.meshing = True
            if not source.h_given:
                err.default_h = source.h
            else:
                err.args = (f"{err}; try another mesh size (--h) or heal the model (--heal TOLERANCE)",)
            raise
        table, _ = _node_table(gmsh)
        blocks = []
        for _, vol in gmsh.model.getEntities(3):
            types, _, enodes = gmsh.model.mesh.getElements(3, vol)
            if list(types) != [GMSH_TET10]:
                raise CadTopologyError(f"volume {vol} was not meshed with 10-node tetrahedra ({list(types)})")
            blocks.append(np.asarray(enodes[0], dtype=np.int64).reshape(-1, 10))
        volume = sum(gmsh.model.occ.getMass(3, v) for _, v in gmsh.model.getEntities(3))
        local = np.asarray(gmsh.model.mesh.getElementProperties(GMSH_TET10)[4]).reshape(10, 3)
    tets = np.vstack(blocks)
    edge_node = _tet10_edge_nodes(local)
    corners = np.unique(tets[:, :4])
    vertex_of = np.full(len(table), -1, dtype=np.int64)
    vertex_of[corners] = np.arange(len(corners))
    order = np.argsort(vertex_of[tets[:, :4]], axis=1)  # ascending corners
    rows = np.arange(len(tets))[:, None]
    edges = np.array([[a, b] for a in range(4) for b in range(a + 1, 4)])
    mid = edge_node[order[:, edges[:, 0]], order[:, edges[:, 1]]]  # (m, 6) local gmsh node of each sorted edge
    nodes_local = np.hstack([order, mid])
    node_tags = tets[rows, nodes_local]
    cells = vertex_of[node_tags[:, :4]]
    shape = CadSolid(
        source,
        cells,
        table[node_tags],
        table[corners],
        float(volume),
        source=f"{path} (solid)",
        notes=(*notes, f"CAD solid: {len(cells)} quadratic tetrahedra from gmsh (h = {source.h:.3g})"),
    )
    logger.info("read %s as a solid: %d tetrahedra", path, len(cells))
    return shape


#: Mesh sizes tried, as factors of the default, when gmsh cannot mesh the volumes at the default size.
SOLID_SIZE_RETRIES = (0.5, 2.0, 0.25)


def _read_solid_sized(path: Path, h: float | None, unit: str | None, heal: float | None, why: str) -> CadSolid:
    """:func:`_read_solid`; at the default size gmsh's boundary recovery fails on some models ("a segment and
    a facet intersect"), so then finer and coarser sizes are tried, each in a fresh session, and the size that
    worked is noted.  A size the user chose is not changed: the error names the remedy."""
    try:
        return _read_solid(path, h, unit, heal, why)
    except CadTopologyError as err:
        default = getattr(err, "default_h", None)
        if default is None:
            raise
        first = err
    tried = [default]
    for factor in SOLID_SIZE_RETRIES:
        size = float(f"{default * factor:.3g}")
        tried.append(size)
        logger.warning("%s: gmsh cannot mesh the volumes at h = %.3g; trying h = %.3g", path, tried[-2], size)
        note = (
            f"gmsh could not mesh the volumes at the default size h = {default:.3g} ({first}); meshed at h = {size:g}"
        )
        try:
            return _read_solid(path, size, unit, heal, "; ".join(x for x in (why, note) if x))
        except CadTopologyError as err:
            if getattr(err, "meshing", False) is False:
                raise
    raise CadTopologyError(
        f"{first} — tried h = {', '.join(f'{x:.3g}' for x in tried)}; give another mesh size with --h, or heal "
        "the model (--heal TOLERANCE)"
    ) from None


def _tet10_edge_nodes(local: np.ndarray) -> np.ndarray:
    """``E[i, j]``: gmsh's local index of the node on edge ``(i, j)`` of a 10-node tetrahedron."""
    verts = local[:4]
    table = np.full((4, 4), -1, dtype=np.int64)
    for node in range(4, 10):
        for i in range(4):
            for j in range(i + 1, 4):
                if np.allclose(local[node], 0.5 * (verts[i] + verts[j])):
                    table[i, j] = table[j, i] = node
    return table
