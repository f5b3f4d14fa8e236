"""Where shapes come from: one registry of file readers by suffix, and :func:`load_shape`.

Readers (each returns a :class:`~shapedna.geometry.Shape`):

- meshes: OFF natively, OBJ/PLY/STL/VTK/VTU/MSH/… through meshio (extra ``io``),
  see :mod:`shapedna.geometry.mesh_files`; any suffix not registered is tried as a mesh;
- NURBS patches: ``.json`` (shapedna's or geomdl's) and Rhino ``.3dm`` (extra ``rhino``),
  see :mod:`shapedna.geometry.parametric.nurbs`;
- images: ``.png``, ``.jpg``, … as height fields (extra ``image``),
  see :mod:`shapedna.geometry.parametric.heightfield`.

A new file format is one function ``reader(path, options) -> Shape`` and one
:func:`register_reader` call.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import ShapeSpecError
from .catalog import shape_from_spec
from .mesh.triangle import REPAIRS
from .mesh_files import read_mesh
from .parametric.heightfield import IMAGE_SUFFIXES, read_height_field
from .parametric.nurbs_files import read_nurbs_surface
from .shape import Shape

__all__ = ["SHAPE_FILE_SUFFIXES", "ReadOptions", "load_shape", "read_shape", "register_reader"]

#: Files that hold a shape: meshes (surface or volume) and NURBS patches (what a folder given to ``db add`` offers).
SHAPE_FILE_SUFFIXES = (".off", ".obj", ".ply", ".stl", ".vtk", ".vtu", ".msh", ".mesh", ".json", ".3dm")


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
    """

    h: float | None = None
    resolution: int | None = None
    repair: str | None = None
    height_scale: float = 0.1


Reader = Callable[[Path, ReadOptions], Shape]
_READERS: dict[str, Reader] = {}


def register_reader(suffixes: Sequence[str], reader: Reader) -> None:
    """Read files ending in ``suffixes`` (``".step"``, case-insensitive) with ``reader(path, options)``."""
    for suffix in suffixes:
        _READERS[suffix.lower()] = reader


def _mesh_reader(path: Path, options: ReadOptions) -> Shape:
    return read_mesh(path, allow_degenerate=options.repair == "drop-degenerate").repaired(options.repair)


def _nurbs_reader(path: Path, options: ReadOptions) -> Shape:
    return read_nurbs_surface(path, h=options.h, resolution=options.resolution)


def _image_reader(path: Path, options: ReadOptions) -> Shape:
    return read_height_field(path, scale=options.height_scale, resolution=options.resolution)


register_reader((".json", ".3dm"), _nurbs_reader)
register_reader(IMAGE_SUFFIXES, _image_reader)


def read_shape(path: str | Path, options: ReadOptions | None = None) -> Shape:
    """The shape in the file ``path``, read by the reader registered for its suffix (meshes by default)."""
    path = Path(path)
    return _READERS.get(path.suffix.lower(), _mesh_reader)(path, options or ReadOptions())


def load_shape(
    shape: Shape | str | Path,
    *,
    h: float | None = None,
    resolution: int | None = None,
    repair: str | None = None,
    height_scale: float = 0.1,
) -> Shape:
    """A shape from a shape object, a file path, or a built-in shape spec (``"torus:R=2,r=1"``).

    A string names a file if such a file exists, else a built-in shape (see
    :mod:`shapedna.geometry.catalog`).  ``repair="drop-degenerate"`` removes
    zero-area triangles (and says so in the mesh's notes); without it they are
    an error.  An image file becomes the height field ``z = height_scale ·
    luminance`` over ``[0, 1] × [0, aspect]``; a ``.json`` file is read as a
    NURBS patch.
    """
    if repair is not None and repair not in REPAIRS:
        raise ValueError(f"unknown repair {repair!r}; available: {', '.join(REPAIRS)}")
    if isinstance(shape, Shape):
        return shape.repaired(repair)
    path = Path(shape)
    if path.is_file():
        return read_shape(path, ReadOptions(h=h, resolution=resolution, repair=repair, height_scale=height_scale))
    text = str(shape)
    if text.lower().startswith("polygon:"):
        return shape_from_spec(text, h=h, resolution=resolution)
    if path.suffix.lower() in SHAPE_FILE_SUFFIXES or "/" in text:
        raise FileNotFoundError(f"mesh file not found: {text}")
    try:
        return shape_from_spec(text, h=h, resolution=resolution)
    except ShapeSpecError as err:
        raise ShapeSpecError(f"{text!r} is neither a mesh file nor a built-in shape: {err}") from None
