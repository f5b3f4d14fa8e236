"""Where shapes come from: one registry of file readers by suffix, and :func:`load_shape`.

Readers (each returns a :class:`~shapedna.geometry.Shape`):

- meshes: OFF natively, OBJ/PLY/STL/VTK/VTU/MSH/… through meshio (extra ``io``),
  see :mod:`shapedna.geometry.mesh_files`; any suffix not registered is tried as a mesh;
- NURBS patches: ``.json`` (shapedna's or geomdl's) and Rhino ``.3dm`` (extra ``rhino``),
  see :mod:`shapedna.geometry.parametric.nurbs`;
- images: ``.png``, ``.jpg``, … as height fields (extra ``image``),
  see :mod:`shapedna.geometry.parametric.heightfield`;
- CAD models (``.step``, ``.iges``, ``.brep``) and point clouds (``.xyz``, ``.las``, …):
  refused, with what to do.

A new file format is one function ``reader(path, options) -> Shape`` and one
:func:`register_reader` call.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from .._optional import available
from ..errors import ShapeSpecError, UnsupportedFormatError
from .catalog import shape_from_spec
from .mesh.triangle import REPAIRS
from .mesh_files import (
    POINT_CLOUD_REMEDY,
    check_input_file,
    meshio_knows,
    read_mesh,
)
from .parametric.heightfield import IMAGE_SUFFIXES, read_height_field
from .parametric.nurbs_files import read_nurbs_surface
from .shape import Shape

__all__ = [
    "READ_RECIPE_VERSION",
    "SHAPE_FILE_SUFFIXES",
    "ReadOptions",
    "load_shape",
    "read_recipe",
    "read_shape",
    "register_reader",
]

#: Files that hold a shape: meshes (surface or volume) and NURBS patches (what a folder given to ``db add`` offers).
SHAPE_FILE_SUFFIXES = (".off", ".obj", ".ply", ".stl", ".vtk", ".vtu", ".msh", ".mesh", ".json", ".3dm")

#: How files are read (welding, checks, quad splits); a change of reading
#: that changes the meshes it gives bumps it, so that spectra read the old way are not mixed in.
READ_RECIPE_VERSION = "read-v2"

#: CAD models (exact surfaces, no mesh) and point clouds (no surface): refused with what to do.
CAD_SUFFIXES = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")
POINT_CLOUD_SUFFIXES = (".xyz", ".pts", ".las", ".laz", ".pcd", ".pwn", ".e57")


def read_recipe(*, weld: bool = True, repair: str | None = None) -> str:
    """The canonical description of how the input was read, e.g. ``"read-v2;weld;repair=drop-degenerate"``."""
    return ";".join([READ_RECIPE_VERSION, "weld" if weld else "no-weld", *([f"repair={repair}"] if repair else [])])


@dataclass(frozen=True)
class ReadOptions:
    """What a reader may need besides the path.

    Attributes
    ----------
    h, resolution : optional
        Mesh size of shapes meshed on reading (NURBS lattices, height-field grids).
    repair : str or None
        Repair asked for (see :data:`~shapedna.geometry.mesh.triangle.REPAIRS`).
    height_scale : float
        Height of an image's brightest pixel.
    weld : bool
        Weld coincident vertices of meshes (see :mod:`~shapedna.geometry.mesh.weld`).
    """

    h: float | None = None
    resolution: int | None = None
    repair: str | None = None
    height_scale: float = 0.1
    weld: bool = True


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


def _cad_refusal(path: Path, options: ReadOptions) -> Shape:
    raise UnsupportedFormatError(
        f"{path} is a CAD model ({path.suffix.lstrip('.').upper()}: exact surfaces, no mesh); shapedna reads "
        f"meshes: tessellate it first (e.g. 'gmsh {path.name} -2 -o {path.stem}.msh', or an STL export "
        "from FreeCAD or your CAD program) and give that mesh"
    )


def _point_cloud_refusal(path: Path, options: ReadOptions) -> Shape:
    raise UnsupportedFormatError(
        f"{path} is a point cloud ({path.suffix} files hold points only); {POINT_CLOUD_REMEDY}"
    )


register_reader((".json", ".3dm"), _nurbs_reader)
register_reader(IMAGE_SUFFIXES, _image_reader)
register_reader(CAD_SUFFIXES, _cad_refusal)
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
    refusals = (_cad_refusal, _point_cloud_refusal)
    others = sorted(s for s, r in _READERS.items() if r not in refusals and r is not _mesh_reader)
    return (
        "it reads meshes (.off, .obj, .ply, .stl, .vtk, .vtu, .msh, .mesh and the other formats of meshio) and "
        f"{', '.join(others)} files (NURBS patches, images): convert the file to one of these"
    )


def load_shape(
    shape: Shape | str | Path,
    *,
    h: float | None = None,
    resolution: int | None = None,
    repair: str | None = None,
    height_scale: float = 0.1,
    weld: bool = True,
) -> Shape:
    """A shape from a shape object, a file path, or a built-in shape spec (``"torus:R=2,r=1"``).

    A string names a file if such a file exists, else a built-in shape (see
    :mod:`shapedna.geometry.catalog`).  ``repair="drop-degenerate"`` removes
    zero-area triangles (and says so in the mesh's notes); without it they are
    an error.  An image file becomes the height field ``z = height_scale ·
    luminance`` over ``[0, 1] × [0, aspect]``; a ``.json`` file is read as a
    NURBS patch.  Meshes read from files have their coincident vertices welded
    unless ``weld=False`` (see :mod:`shapedna.geometry.mesh.weld`); a
    :class:`Shape` is taken as it is.
    """
    if repair is not None and repair not in REPAIRS:
        raise ValueError(f"unknown repair {repair!r}; available: {', '.join(REPAIRS)}")
    if isinstance(shape, Shape):
        return shape.repaired(repair)
    options = ReadOptions(h=h, resolution=resolution, repair=repair, height_scale=height_scale, weld=weld)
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
        raise ShapeSpecError(f"{text!r} is neither a mesh file nor a built-in shape: {err}") from None
