"""Mesh files: reading surface and volume meshes, writing OFF.

OFF (including comments, ``COFF``/``NOFF``/``CNOFF`` headers, colours and
polygonal faces) is read by shapedna itself; OBJ, PLY, STL, VTK, VTU and the
other formats meshio knows go through meshio (extra ``io``).  Quads and
polygons are triangulated — quads along their shorter diagonal (the other one
where the shorter leaves a zero-area triangle), larger polygons by ear clipping
in their best-fit plane — and coincident vertices are welded
(:mod:`~shapedna.geometry.mesh.weld`); the mesh's ``notes`` say so.

A file that cannot be read gives a :class:`~shapedna.errors.MeshFormatError`
naming it and what to do, whatever the parser did (meshio calls ``sys.exit``
on some files; that is caught too).
"""

from __future__ import annotations

import contextlib
import io
import logging
import warnings
from pathlib import Path

import numpy as np

from .._optional import require
from ..errors import EmptyMeshError, MeshError, MeshFormatError, ShapeFileNotFoundError, UnsupportedFormatError
from .mesh import quality
from .mesh.tet import TetMesh
from .mesh.triangle import DEGENERACY_TOLERANCE, TriangleMesh
from .mesh.weld import split_bowties, weld_mode, welded_cells
from .off_format import POINT_CLOUD_REMEDY, read_off

__all__ = [
    "MESHIO_SURFACE_TYPES",
    "POINT_CLOUD_REMEDY",
    "check_input_file",
    "mesh_from_cells",
    "mesh_from_faces",
    "meshio_cells",
    "meshio_knows",
    "read_mesh",
    "read_off",
    "triangulate_faces",
    "write_off",
]

logger = logging.getLogger(__name__)

MESHIO_SURFACE_TYPES = ("triangle", "quad", "polygon")


def read_mesh(path: str | Path, *, allow_degenerate: bool = False, weld: bool | str = True) -> TriangleMesh | TetMesh:
    """Read a mesh file: a :class:`TriangleMesh` for surfaces, a :class:`TetMesh` for volume meshes.

    Parameters
    ----------
    path : str or Path
        ``.off`` is read natively; other extensions via meshio.
    allow_degenerate : bool
        Passed to :class:`TriangleMesh`.
    weld : bool or {"manifold", "all", "none"}
        Weld coincident vertices where that closes a crack (``True``/``"manifold"``), all of them
        (``"all"``), or none (``False``; see :mod:`~shapedna.geometry.mesh.weld`).

    Raises
    ------
    ShapeFileNotFoundError
        The file does not exist, or is a folder.
    MeshFormatError
        The file is not a readable mesh (:class:`UnsupportedFormatError`: a point cloud).
    MeshError
        The mesh it holds is invalid.
    """
    path = check_input_file(path)
    if path.suffix.lower() == ".off":
        points, faces = read_off(path)
        tets = None
    else:
        try:
            points, faces, tets = meshio_cells(_meshio_read(path), str(path))
        except MeshFormatError as err:
            if path.suffix.lower() != ".ply":
                raise
            (points, faces), tets = _own_ply(path, err), None
    if path.suffix.lower() == ".stl" and weld_mode(weld) == "manifold" and tets is None and len(faces) == 1:
        # STL repeats every vertex and meshio merged the copies: its bow-ties are welds the rule did not make
        points, split, n_split = split_bowties(np.asarray(points, dtype=np.float64), faces[0])
        faces = [split] if n_split else faces
    return mesh_from_faces(points, faces, tets, source=str(path), weld=weld, allow_degenerate=allow_degenerate)


def mesh_from_faces(
    points: np.ndarray,
    faces: list[np.ndarray],
    tets: np.ndarray | None = None,
    *,
    source: str = "",
    weld: bool | str = True,
    allow_degenerate: bool = False,
) -> TriangleMesh | TetMesh:
    """The :class:`TetMesh` of ``tets`` if given, else the :class:`TriangleMesh` of ``faces`` (grouped by size)."""
    if tets is not None:
        return mesh_from_cells(points, tets, source=source, weld=weld)
    try:
        tris, notes = triangulate_faces(np.asarray(points, dtype=np.float64), faces)
    except MeshError as err:
        raise type(err)(f"{source}: {err}" if source else str(err)) from None
    for note in notes:
        logger.info("%s: %s", source, note)
    return mesh_from_cells(
        points, tris, source=source, notes=tuple(notes), weld=weld, allow_degenerate=allow_degenerate
    )


def check_input_file(path: str | Path) -> Path:
    """``path`` as a :class:`~pathlib.Path` if it is a file; :class:`ShapeFileNotFoundError` if missing or a folder."""
    path = Path(path)
    if path.is_dir():
        raise ShapeFileNotFoundError(
            f"{path} is a folder, not a shape file; give one mesh file (or use 'shapedna db add FOLDER', "
            "which takes every shape file in a folder)"
        )
    if not path.is_file():
        raise ShapeFileNotFoundError(f"mesh file not found: {path}")
    return path


def mesh_from_cells(
    points: np.ndarray,
    cells: np.ndarray,
    *,
    source: str = "",
    notes: tuple[str, ...] = (),
    weld: bool | str = True,
    allow_degenerate: bool = False,
) -> TriangleMesh | TetMesh:
    """A :class:`TriangleMesh` (cells of 3 vertices) or :class:`TetMesh` (4) with coincident vertices welded.

    ``points`` are checked (real, finite, in range) before welding; welding
    renumbers the cells only and adds a note (see :func:`~.mesh.weld.welded_cells`).
    """
    quality.check_coordinates(points, source=source)
    pts = np.asarray(points, dtype=np.float64)
    cells = np.asarray(cells)
    if cells.dtype.kind == "f" and cells.size and np.all(np.mod(cells, 1) == 0):
        cells = cells.astype(np.intp)  # integral floats (as some libraries store them) are indices
    if cells.ndim != 2 or cells.shape[1] not in (3, 4):
        raise MeshError(
            f"cells{f' of {source}' if source else ''} must be triangles (m, 3) or tetrahedra (m, 4), got {cells.shape}"
        )
    if len(pts) == 0 or len(cells) == 0:
        kind = "triangles" if cells.shape[1] == 3 else "tetrahedra"
        raise EmptyMeshError(f"{source or 'the mesh'} is empty ({len(pts)} points, {len(cells)} {kind})")
    mode = weld_mode(weld)
    if (
        mode != "none"
        and np.issubdtype(cells.dtype, np.integer)
        and pts.ndim == 2
        and np.isfinite(pts).all()
        and cells.min() >= 0
        and cells.max() < len(pts)
    ):
        cells, weld_notes = welded_cells(pts, cells, source=source, mode=mode)
        notes = (*notes, *weld_notes)
    if cells.shape[1] == 4:
        return TetMesh(pts, cells, source=source, notes=notes)
    return TriangleMesh(pts, cells, source=source, notes=notes, allow_degenerate=allow_degenerate)


def write_off(mesh: TriangleMesh, path: str | Path) -> Path:
    """Write ``mesh`` as an OFF file with coordinates that round-trip exactly (17 significant digits)."""
    path = Path(path)
    with path.open("w") as fh:
        fh.write(f"OFF\n{mesh.n_points} {mesh.n_cells} 0\n")
        np.savetxt(fh, mesh.points, fmt="%.17g")
        np.savetxt(fh, np.column_stack([np.full(mesh.n_cells, 3), mesh.cells]), fmt="%d")
    return path


def meshio_knows(path: Path) -> bool:
    """Whether meshio (extra ``io``) has a format for the suffix of ``path`` (raises if meshio is missing)."""
    meshio = require("meshio", extra="io", purpose=f"reading {path.suffix or 'this'} files")
    table = meshio.extension_to_filetypes
    suffixes = [s.lower() for s in path.suffixes]
    return any("".join(suffixes[i:]) in table for i in range(len(suffixes)))


def _own_ply(path: Path, meshio_error: MeshFormatError) -> tuple[np.ndarray, list[np.ndarray]]:
    """A PLY file meshio refused (an ``edge`` element, say), read by :func:`~.ply_format.read_ply`; if that fails
    too, meshio's error stands."""
    from .ply_format import read_ply

    try:
        points, faces = read_ply(path)
    except MeshFormatError:
        raise meshio_error from None
    if not faces:
        raise meshio_error
    logger.info("%s: read by shapedna's PLY reader (meshio refused it: %s)", path, meshio_error)
    return points, faces


def _meshio_read(path: Path) -> object:
    """``meshio.read(path)``; whatever meshio prints and raises (even ``SystemExit``) becomes one MeshFormatError."""
    meshio = require("meshio", extra="io", purpose=f"reading {path.suffix or 'this'} files")
    said = io.StringIO()
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            warnings.simplefilter("ignore", RuntimeWarning)
            return meshio.read(path)
    except (Exception, SystemExit) as err:  # meshio raises many types and calls sys.exit on some files
        reason = said.getvalue() if isinstance(err, SystemExit) else f"{said.getvalue()} {type(err).__name__}: {err}"
        reason = " ".join(reason.split()) or type(err).__name__
        kind = path.suffix.lstrip(".").upper() or "a mesh"
        raise MeshFormatError(
            f"cannot read {path} as {kind} (meshio: {reason}); the file may be truncated, corrupt or use a "
            "feature meshio does not read: check it, or convert it to OFF or binary PLY (e.g. with MeshLab)"
        ) from None


def meshio_cells(m: object, source: str) -> tuple[np.ndarray, list[np.ndarray], np.ndarray | None]:
    """Points, surface faces grouped by size, and tetrahedra (or None) of a ``meshio.Mesh`` (``source`` names it)."""
    path = source
    points = np.asarray(m.points, dtype=np.float64)
    tets = [np.asarray(c.data, dtype=np.intp) for c in m.cells if c.type == "tetra"]
    if any(c.type.startswith("tetra") and c.type != "tetra" for c in m.cells):
        raise MeshFormatError(f"{path} holds higher-order tetrahedra; only linear 'tetra' cells are read")
    if tets:  # a volume mesh: boundary triangles stored alongside are not the shape
        return points, [], np.vstack(tets)
    faces = [np.asarray(c.data, dtype=np.intp) for c in m.cells if c.type in MESHIO_SURFACE_TYPES]
    faces += [
        np.asarray(c.data, dtype=np.intp) for c in m.cells if c.type.startswith("polygon") and c.type != "polygon"
    ]
    if not faces:
        if not len(points):
            raise MeshFormatError(
                f"{path} holds no vertices and no cells: it is empty, or not a mesh file meshio can parse; check it"
            )
        if not any(len(c.data) for c in m.cells):
            raise UnsupportedFormatError(
                f"{path} holds {len(points)} points and no faces: a point cloud; {POINT_CLOUD_REMEDY}"
            )
        kinds = ", ".join(sorted({c.type for c in m.cells}))
        raise MeshFormatError(
            f"{path} holds neither surface triangles nor tetrahedra (cell types: {kinds}); a spectrum needs a "
            "surface (triangles, quads, polygons) or a solid (tetrahedra)"
        )
    return points, faces, None


def triangulate_faces(points: np.ndarray, faces: list[np.ndarray]) -> tuple[np.ndarray, list[str]]:
    """Triangles from faces grouped by size, and notes on what was triangulated.

    Quads are split along the shorter diagonal; faces with more vertices by ear
    clipping in the plane of the face (Newell normal), which handles
    non-convex polygons.
    """
    tris: list[np.ndarray] = []
    notes: list[str] = []
    for group in faces:
        if group.size == 0:
            continue
        k = group.shape[1]
        if group.min() < 0 or group.max() >= len(points):
            raise MeshError(
                f"face vertex indices must lie in [0, {len(points) - 1}], found {group.min()}..{group.max()}"
            )
        if k == 3:
            tris.append(group)
        elif k == 4:
            tris += _split_quads(points, group, notes)
        else:
            out = [_ear_clip(points, f) for f in group]
            tris.append(np.vstack(out))
            notes.append(f"triangulated {len(group)} {k}-gons by ear clipping")
    if not tris:
        return np.zeros((0, 3), dtype=np.intp), notes
    return np.vstack(tris), notes


def _split_quads(points: np.ndarray, quads: np.ndarray, notes: list[str]) -> list[np.ndarray]:
    """Two triangles per quad, along the shorter diagonal unless only the other one gives two good triangles.

    Good: of non-zero area, facing the same side.  A quad with three corners on a
    line (CGAL's ``mpi.off``) has one diagonal without a zero-area triangle; a
    non-convex (dart) quad has one inside it, the other folds the triangles over.
    """
    p = points[quads]
    d02 = np.linalg.norm(p[:, 2] - p[:, 0], axis=1)
    d13 = np.linalg.norm(p[:, 3] - p[:, 1], axis=1)
    use02 = d02 <= d13
    splits = {True: (quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]), False: (quads[:, [0, 1, 3]], quads[:, [1, 2, 3]])}
    good = {key: _good_pair(points, a, b) for key, (a, b) in splits.items()}
    other = np.where(use02, ~good[True] & good[False], ~good[False] & good[True])
    use02 ^= other
    a = np.where(use02[:, None], splits[True][0], splits[False][0])
    b = np.where(use02[:, None], splits[True][1], splits[False][1])
    note = f"triangulated {len(quads)} quads along their shorter diagonal"
    if other.any():
        note += f" ({int(other.sum())} along the longer one, where the shorter gives a zero-area or folded triangle)"
    notes.append(note)
    return [a, b]


def _good_pair(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether triangles ``a[i]`` and ``b[i]`` both have non-zero area and face the same side."""
    pa, pb = points[a], points[b]
    na = np.cross(pa[:, 1] - pa[:, 0], pa[:, 2] - pa[:, 0])
    nb = np.cross(pb[:, 1] - pb[:, 0], pb[:, 2] - pb[:, 0])
    nondegenerate = (quality.triangle_shape_ratio(points, a) >= DEGENERACY_TOLERANCE) & (
        quality.triangle_shape_ratio(points, b) >= DEGENERACY_TOLERANCE
    )
    return nondegenerate & (np.einsum("ij,ij->i", na, nb) > 0)


def _ear_clip(points: np.ndarray, face: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of one polygonal face, in the plane of its Newell normal."""
    from .meshing.polygon import ear_clip

    p3 = points[face]
    normal = np.sum(np.cross(p3, np.roll(p3, -1, axis=0)), axis=0)  # Newell
    axis = int(np.argmax(np.abs(normal)))
    p = p3[:, [i for i in range(3) if i != axis]]
    signed_area = np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    if signed_area < 0:  # make the projected polygon counter-clockwise
        p = p[:, ::-1]
    try:
        tris = ear_clip(p)
    except MeshError:
        raise MeshError(f"polygon face {face.tolist()} is not simple; cannot triangulate it") from None
    return face[np.array(tris, dtype=np.intp)]
