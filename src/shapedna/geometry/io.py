"""Where shapes come from: one registry of file readers by suffix, and :func:`load_shape`.

Readers (each returns a :class:`~shapedna.geometry.Shape`):

- meshes: OFF natively, OBJ/PLY/STL/VTK/VTU/MSH/… through meshio (extra ``io``),
  see :mod:`shapedna.geometry.mesh_files`; any suffix not registered is tried as a mesh;
- NURBS patches: ``.json`` (shapedna's or geomdl's) and Rhino ``.3dm`` (extra ``rhino``),
  see :mod:`shapedna.geometry.parametric.nurbs`;
- images: ``.png``, ``.jpg``, … as height fields (extra ``image``),
  see :mod:`shapedna.geometry.parametric.heightfield`;
- CAD models (``.step``, ``.iges``, ``.brep``) through gmsh (extra ``cad``),
  see :mod:`shapedna.geometry.cad`;
- point clouds (``.xyz``, ``.las``, …): refused, with what to do.

A new file format is one function ``reader(path, options) -> Shape`` and one
:func:`register_reader` call.  In-memory meshes (arrays, ``trimesh``, ``lapy``,
``meshio``, ``pyvista`` objects) are made shapes by the coercions registered with
:func:`register_coercion`, which never import a library that is not already imported.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._optional import available
from .._options import UNSET, grouped
from ..errors import ShapeSpecError, UnsupportedFormatError, UnsupportedShapeError
from .catalog import SHAPES, shape_from_spec
from .mesh_files import (
    POINT_CLOUD_REMEDY,
    check_input_file,
    mesh_from_cells,
    mesh_from_faces,
    meshio_cells,
    meshio_knows,
    read_mesh,
)
from .parametric.heightfield import IMAGE_SUFFIXES, read_height_field
from .parametric.nurbs_files import read_nurbs_surface
from .read_options import ReadOptions
from .shape import Shape

__all__ = [
    "SHAPE_FILE_SUFFIXES",
    "ReadOptions",
    "instance_of",
    "load_shape",
    "read_shape",
    "register_coercion",
    "register_reader",
]

#: CAD models (exact B-Rep surfaces, read through gmsh: extra ``cad``).
CAD_SUFFIXES = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")
#: Files that hold a shape: meshes (surface or volume), NURBS patches and CAD models (what a folder given to
#: ``db add`` offers).
SHAPE_FILE_SUFFIXES = (".off", ".obj", ".ply", ".stl", ".vtk", ".vtu", ".msh", ".mesh", ".json", ".3dm", *CAD_SUFFIXES)

#: Point clouds (no surface): refused with what to do.
POINT_CLOUD_SUFFIXES = (".xyz", ".pts", ".las", ".laz", ".pcd", ".pwn", ".e57")


Reader = Callable[[Path, ReadOptions], Shape]
_READERS: dict[str, Reader] = {}


def register_reader(suffixes: Sequence[str], reader: Reader) -> None:
    """Read files ending in ``suffixes`` (``".step"``, case-insensitive) with ``reader(path, options)``."""
    for suffix in suffixes:
        _READERS[suffix.lower()] = reader


def _mesh_reader(path: Path, options: ReadOptions) -> Shape:
    mesh = read_mesh(path, allow_degenerate=options.repair == "drop-degenerate", weld=options.weld)
    return mesh.repaired(options.repair)


def _nurbs_reader(path: Path, options: ReadOptions) -> Shape:
    return read_nurbs_surface(path, h=options.h, resolution=options.resolution)


def _image_reader(path: Path, options: ReadOptions) -> Shape:
    return read_height_field(path, scale=options.height_scale, resolution=options.resolution)


def _cad_reader(path: Path, options: ReadOptions) -> Shape:
    from .cad import read_cad  # gmsh is imported only here, when a CAD file is read
    from .cad.session import probe_time_limit

    with probe_time_limit(options.cad_time_limit):
        return read_cad(path, h=options.h, unit=options.unit, heal=options.heal)


def _point_cloud_refusal(path: Path, options: ReadOptions) -> Shape:
    raise UnsupportedFormatError(
        f"{path} is a point cloud ({path.suffix} files hold points only); {POINT_CLOUD_REMEDY}"
    )


register_reader((".json", ".3dm"), _nurbs_reader)
register_reader(IMAGE_SUFFIXES, _image_reader)
register_reader(CAD_SUFFIXES, _cad_reader)
register_reader(POINT_CLOUD_SUFFIXES, _point_cloud_refusal)


def read_shape(path: str | Path, options: ReadOptions | None = None) -> Shape:
    """The shape in the file ``path``, read by the reader registered for its suffix (meshes by default).

    A suffix that no reader is registered for and meshio does not know is refused
    with what is supported.
    """
    path = check_input_file(path)
    suffix = path.suffix.lower()
    reader = _READERS.get(suffix)
    if reader is None:
        if suffix not in SHAPE_FILE_SUFFIXES and not (available("meshio") and meshio_knows(path)):
            raise UnsupportedFormatError(f"{path}: shapedna cannot read {_kind(suffix)}; {_supported()}")
        reader = _mesh_reader
    return reader(path, options or ReadOptions())


def _kind(suffix: str) -> str:
    return f"'{suffix}' files" if suffix else "files without a suffix (it chooses the reader by suffix)"


def _supported() -> str:
    refusals = (_point_cloud_refusal,)
    others = sorted(s for s, r in _READERS.items() if r not in refusals and r is not _mesh_reader)
    return (
        "it reads meshes (.off, .obj, .ply, .stl, .vtk, .vtu, .msh, .mesh and the other formats of meshio) and "
        f"{', '.join(others)} files (NURBS patches, images): convert the file to one of these"
    )


# -- in-memory shapes ----------------------------------------------------------------------------------

Coercion = Callable[[Any, ReadOptions], Shape]
_COERCIONS: list[tuple[Callable[[object], bool], Coercion, str]] = []


def register_coercion(accepts: Callable[[object], bool], coerce: Coercion, *, describe: str) -> None:
    """Objects for which ``accepts(obj)`` is true become shapes by ``coerce(obj, options)``.

    ``describe`` names what is accepted (for the error on anything else).  Use
    :func:`instance_of` as ``accepts`` for classes of optional libraries.
    """
    _COERCIONS.append((accepts, coerce, describe))


def instance_of(module: str, *names: str) -> Callable[[object], bool]:
    """A test for instances of ``module.<name>`` that never imports ``module``.

    An object of a library's class can only exist once the library is imported,
    so the test looks the classes up in :data:`sys.modules` and is false while
    ``module`` is not there.
    """

    def accepts(obj: object) -> bool:
        mod = sys.modules.get(module)
        if mod is None:
            return False
        types = tuple(t for t in (getattr(mod, name, None) for name in names) if isinstance(t, type))
        return bool(types) and isinstance(obj, types)

    return accepts


def _coerced(obj: object, options: ReadOptions) -> Shape:
    for accepts, coerce, _ in _COERCIONS:
        if accepts(obj):
            return coerce(obj, options).repaired(options.repair)
    accepted = ", ".join(describe for _, _, describe in _COERCIONS)
    raise UnsupportedShapeError(
        f"cannot make a shape of a {type(obj).__module__}.{type(obj).__qualname__}; accepted: a Shape, a path "
        f"or shape spec (str or os.PathLike), {accepted}"
    )


def _from_cells(points: object, cells: object, source: str, options: ReadOptions) -> Shape:
    return mesh_from_cells(
        points, cells, source=source, weld=options.weld, allow_degenerate=options.repair == "drop-degenerate"
    )


def _is_array_pair(obj: object) -> bool:
    return isinstance(obj, (tuple, list)) and len(obj) == 2 and not any(isinstance(a, (str, bytes)) for a in obj)


def _from_arrays(obj: Any, options: ReadOptions) -> Shape:
    try:
        points, cells = np.asarray(obj[0]), np.asarray(obj[1])
    except ValueError:  # ragged rows: numpy cannot make an array of them
        raise UnsupportedShapeError(
            "(vertices, faces) arrays have rows of different lengths; give (n, 3) points and (m, 3) or (m, 4) cells"
        ) from None
    if points.ndim != 2 or cells.ndim != 2 or cells.shape[1] not in (3, 4):
        raise UnsupportedShapeError(
            f"(vertices, faces) arrays must be (n, 3) points and (m, 3) triangles or (m, 4) tetrahedra, "
            f"got {points.shape} and {cells.shape}"
        )
    return _from_cells(points, cells, "(vertices, faces) arrays", options)


def _from_meshio(obj: Any, options: ReadOptions) -> Shape:
    allow = options.repair == "drop-degenerate"
    return mesh_from_faces(
        *meshio_cells(obj, "meshio.Mesh"), source="meshio.Mesh", weld=options.weld, allow_degenerate=allow
    )


def _from_pyvista(obj: Any, options: ReadOptions) -> Shape:
    faces = padded_faces(np.asarray(obj.faces))
    allow = options.repair == "drop-degenerate"
    return mesh_from_faces(
        np.asarray(obj.points), faces, source="pyvista.PolyData", weld=options.weld, allow_degenerate=allow
    )


def padded_faces(flat: np.ndarray) -> list[np.ndarray]:
    """Faces grouped by size from VTK's flat ``[n0, i…, n1, j…, …]`` array (``pyvista.PolyData.faces``)."""
    flat = np.asarray(flat, dtype=np.intp).ravel()
    if len(flat) == 0:
        return []
    k = int(flat[0])
    if k > 0 and len(flat) % (k + 1) == 0 and np.all(flat[:: k + 1] == k):  # one face size: one reshape
        return [flat.reshape(-1, k + 1)[:, 1:]]
    starts, pos = [], 0
    while pos < len(flat):
        if flat[pos] <= 0:
            raise UnsupportedShapeError(f"a face of {flat[pos]} vertices in a VTK face array (at position {pos})")
        starts.append(pos)
        pos += int(flat[pos]) + 1
    if pos != len(flat):
        raise UnsupportedShapeError("a VTK face array whose last face runs past its end")
    first = np.array(starts)
    sizes = flat[first]
    return [flat[first[sizes == n, None] + 1 + np.arange(n)] for n in np.unique(sizes)]


register_coercion(_is_array_pair, _from_arrays, describe="(vertices, faces) arrays (triangles or tetrahedra)")


def _trimesh_source(mesh: Any) -> str:
    """A trimesh's file when it was loaded from one (``source.file_path``; older trimesh: ``metadata``), else
    ``"trimesh.Trimesh"``."""
    name = getattr(getattr(mesh, "source", None), "file_path", None)
    if not name:
        meta = getattr(mesh, "metadata", None) or {}
        name = meta.get("file_path") or meta.get("file_name")
    return f"trimesh.Trimesh of {name}" if isinstance(name, str) and name else "trimesh.Trimesh"


register_coercion(
    instance_of("trimesh", "Trimesh"),
    lambda m, o: _from_cells(np.asarray(m.vertices), np.asarray(m.faces), _trimesh_source(m), o),
    describe="trimesh.Trimesh",
)
register_coercion(
    instance_of("lapy", "TriaMesh", "TetMesh"),
    lambda m, o: _from_cells(np.asarray(m.v), np.asarray(m.t), f"lapy.{type(m).__name__}", o),
    describe="lapy.TriaMesh or lapy.TetMesh",
)
register_coercion(instance_of("meshio", "Mesh"), _from_meshio, describe="meshio.Mesh")
register_coercion(instance_of("pyvista", "PolyData"), _from_pyvista, describe="pyvista.PolyData")


def load_shape(
    shape: Shape | str | Path | object,
    options: ReadOptions | None = None,
    *,
    h: float | None = UNSET,
    resolution: int | None = UNSET,
    repair: str | None = UNSET,
    height_scale: float = UNSET,
    weld: bool | str = UNSET,
    unit: str | None = UNSET,
    heal: float | bool | None = UNSET,
    solid: bool = UNSET,
) -> Shape:
    """A shape from a shape object, a file path, a built-in shape spec (``"torus:R=2,r=1"``) or an in-memory mesh.

    A string names a file if such a file exists, else a built-in shape (see
    :mod:`shapedna.geometry.catalog`).  ``repair="drop-degenerate"`` removes
    zero-area triangles (and says so in the mesh's notes); without it they are
    an error.  An image file becomes the height field ``z = height_scale ·
    luminance`` over ``[0, 1] × [0, aspect]``; a ``.json`` file is read as a
    NURBS patch.  In-memory meshes: ``(vertices, faces)`` arrays (faces of 3
    vertices: a surface, of 4: a solid), ``trimesh.Trimesh``, ``lapy.TriaMesh``
    and ``lapy.TetMesh``, ``meshio.Mesh``, ``pyvista.PolyData`` (see
    :func:`register_coercion`).  Meshes read from files or memory have their
    coincident vertices welded unless ``weld=False`` (see
    :mod:`shapedna.geometry.mesh.weld`); a :class:`Shape` is taken as it is.  CAD models
    (``.step``, ``.iges``, ``.brep``; extra ``cad``) take ``unit`` (convert or state the
    length unit) and ``heal`` (a sewing tolerance), see :func:`shapedna.geometry.cad.read_cad`.
    ``solid=True`` gives the solid a closed surface encloses (a CAD model's volumes meshed by gmsh,
    a mesh's by TetGen with target edge ``h``; extra ``solid``).

    The reading options are one :class:`~shapedna.geometry.ReadOptions` (``options``) or the
    same fields as keywords (``h=``, ``weld=``, …); giving both is a ``TypeError``.
    """
    flat = {"h": h, "resolution": resolution, "repair": repair, "height_scale": height_scale, "weld": weld}
    flat.update(unit=unit, heal=heal, solid=solid)
    options = grouped(ReadOptions, options, flat, name="options")
    loaded = _loaded(shape, options)
    if options.solid and loaded.dim == 2:
        from .meshing.tetrahedralize import enclosed_solid

        loaded = enclosed_solid(loaded, h=options.h)
    return loaded


def _loaded(shape: Shape | str | Path | object, options: ReadOptions) -> Shape:
    """:func:`load_shape` before ``solid``."""
    h, resolution, repair = options.h, options.resolution, options.repair
    if isinstance(shape, Shape):
        return shape.repaired(repair)
    if not isinstance(shape, (str, os.PathLike)):
        return _coerced(shape, options)
    path = Path(shape)
    if path.is_file() or path.is_dir():
        return read_shape(path, options)
    text = str(shape)
    if text.lower().startswith("polygon:"):
        return shape_from_spec(text, h=h, resolution=resolution)
    if path.suffix.lower() in SHAPE_FILE_SUFFIXES or "/" in text:
        check_input_file(path)  # raises: not found
    try:
        return shape_from_spec(text, h=h, resolution=resolution)
    except ShapeSpecError as err:
        if text.partition(":")[0].strip().lower() in SHAPES:  # a built-in with parameters it refuses
            raise ShapeSpecError(f"{text!r}: {err}") from None
        raise ShapeSpecError(f"{text!r} is neither a mesh file nor a built-in shape: {err}") from None
