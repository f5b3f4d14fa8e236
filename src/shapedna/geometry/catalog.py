"""The built-in shapes and the ``NAME:key=value,...`` spec syntax.

Three kinds: exact surfaces (``sphere``, ``ellipsoid``, ``torus``, ``cylinder``,
``disk``, …; parametrized, see :mod:`shapedna.geometry.parametric.surfaces` and
:mod:`shapedna.geometry.parametric.ogrid`; the genus-2 ``double-torus`` is an
implicit surface, :mod:`shapedna.geometry.implicit`), exact solids (``ball``,
``solid-cylinder``, ``shell``; see :mod:`shapedna.geometry.parametric.solids`) and
straight-sided meshes (``icosphere``, ``torus-mesh``, ``polygon-disk``, and the
flat ``square``, ``rectangle``, ``cube`` and ``box``, whose meshes are exact too;
see :mod:`shapedna.geometry.meshing.polyhedra`).  ``polygon:FILE`` is your own
drum (:mod:`shapedna.geometry.meshing.polygon`).
"""

from __future__ import annotations

import importlib
import inspect
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import ShapeSpecError
from .shape import Shape

__all__ = ["POLYHEDRAL_SHAPES", "SHAPES", "ShapeInfo", "parse_shape_spec", "shape_from_spec"]

#: Built-in shapes that are polyhedral approximations of curved ones.
POLYHEDRAL_SHAPES = ("icosphere", "torus-mesh", "polygon-disk")


@dataclass(frozen=True)
class ShapeInfo:
    """A built-in shape: how to build it and what it is.

    ``target`` is ``"module:function"`` (the module relative to :mod:`shapedna.geometry`), imported
    only when the shape is built or its parameters are read: listing the shapes loads none of them.
    """

    name: str
    target: str
    description: str

    @property
    def builder(self) -> Callable[..., Shape]:
        """The function that builds the shape (its module imported on first use)."""
        module, _, function = self.target.partition(":")
        return getattr(importlib.import_module(module, __package__), function)

    @property
    def parameters(self) -> dict[str, float | str]:
        """Parameters with defaults (``h`` and ``resolution`` are always accepted).

        Numbers, except those whose default is a string: a named choice such as the sphere's
        ``map``, which the builder checks.
        """
        sig = inspect.signature(self.builder)
        return {
            k: p.default
            for k, p in sig.parameters.items()
            if p.kind is p.POSITIONAL_OR_KEYWORD and p.default is not inspect.Parameter.empty
        }


def _shapes() -> dict[str, ShapeInfo]:
    infos = (
        ShapeInfo(
            "sphere",
            ".parametric.surfaces:sphere_surface",
            "exact sphere (radius=1); resolution = subdivisions per icosahedron face; map=gnomonic|slerp|latlon",
        ),
        ShapeInfo(
            "ellipsoid",
            ".parametric.surfaces:ellipsoid_surface",
            "exact ellipsoid with semi-axes (a=1, b=1, c=1), map as the sphere",
        ),
        ShapeInfo("torus", ".parametric.surfaces:torus_surface", "exact torus of revolution (R=2, r=1)"),
        ShapeInfo(
            "cylinder",
            ".parametric.surfaces:cylinder_surface",
            "exact open cylinder (radius=1, height=2), boundary at both ends",
        ),
        ShapeInfo(
            "disk",
            ".parametric.surfaces:disk_surface",
            "exact disk in polar parameters (radius=1); resolution = rings",
        ),
        ShapeInfo(
            "hemisphere",
            ".parametric.surfaces:hemisphere_surface",
            "exact hemisphere (radius=1), boundary at the equator",
        ),
        ShapeInfo(
            "cap",
            ".parametric.surfaces:spherical_cap_surface",
            "exact spherical cap (radius=1, angle=π/2 polar angle)",
        ),
        ShapeInfo(
            "disk-ogrid",
            ".parametric.ogrid:ogrid_disk",
            "exact disk on 5 smooth patches (radius=1), no singular centre",
        ),
        ShapeInfo(
            "cap-ogrid",
            ".parametric.ogrid:ogrid_cap",
            "exact spherical cap (radius=1, angle=π/2) on the O-grid, no singular pole",
        ),
        ShapeInfo("annulus", ".parametric.surfaces:annulus_surface", "exact flat annulus a ≤ |x| ≤ b (a=0.5, b=1)"),
        ShapeInfo(
            "double-torus",
            ".implicit.builders:double_torus_surface",
            "smooth genus-2 surface (χ = −2): tori (R=1, r=0.5) at x = ±d (d=1.25) joined with blend radius 0.4; "
            "resolution = edges around a tube",
        ),
        ShapeInfo("square", ".meshing.polyhedra:square_mesh", "square [0,a]² (a=1), structured triangles"),
        ShapeInfo("rectangle", ".meshing.polyhedra:rectangle_mesh", "rectangle [0,a]×[0,b] (a=1, b=1)"),
        ShapeInfo("cube", ".meshing.polyhedra:cube_mesh", "solid unit cube [0,a]³ (a=1), 6 tetrahedra per grid cell"),
        ShapeInfo("box", ".meshing.polyhedra:box_mesh", "solid box [0,a]×[0,b]×[0,c] (a=1, b=1, c=1)"),
        ShapeInfo(
            "ball",
            ".parametric.solids:ball_solid",
            "exact solid ball (radius=1), cubed-sphere blocks; resolution = centre→surface",
        ),
        ShapeInfo(
            "solid-cylinder",
            ".parametric.solids:solid_cylinder",
            "exact solid cylinder (radius=1, height=2); resolution = axis→side",
        ),
        ShapeInfo(
            "shell",
            ".parametric.solids:shell_solid",
            "exact spherical shell a ≤ |x| ≤ b (a=0.5, b=1); resolution = layers",
        ),
        ShapeInfo(
            "icosphere",
            ".meshing.polyhedra:icosphere",
            "polyhedral icosphere (radius=1); resolution = subdivision level",
        ),
        ShapeInfo("torus-mesh", ".meshing.polyhedra:torus_mesh", "polyhedral torus of revolution (R=2, r=1)"),
        ShapeInfo("polygon-disk", ".meshing.polyhedra:disk_mesh", "polygonal disk (radius=1); resolution = rings"),
    )
    return {s.name: s for s in infos}


SHAPES: dict[str, ShapeInfo] = _shapes()


def parse_shape_spec(spec: str) -> tuple[str, dict[str, float | str]]:
    """Split ``"NAME:key=value,..."`` into the name and a parameter dict.

    Values are numbers (``resolution`` an integer), except for parameters whose
    default is a string (``sphere:map=slerp``): those stay strings, for the
    builder to check.

    Raises
    ------
    ShapeSpecError
        Unknown name, unknown key, or a value that is not a number.
    """
    name, _, rest = spec.partition(":")
    name = name.strip().lower()
    if name not in SHAPES:
        raise ShapeSpecError(f"unknown shape {name!r}; built-in shapes are: {', '.join(SHAPES)}")
    defaults = SHAPES[name].parameters
    allowed = set(defaults) | {"h", "resolution"}
    params: dict[str, float | str] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq:
            raise ShapeSpecError(f"shape parameter {item!r} in {spec!r} must be written key=value")
        if key not in allowed:
            raise ShapeSpecError(f"shape {name!r} has no parameter {key!r}; it accepts: {', '.join(sorted(allowed))}")
        if isinstance(defaults.get(key), str):
            params[key] = value.strip()
            continue
        try:
            params[key] = int(value) if key == "resolution" else float(value)
        except ValueError:
            raise ShapeSpecError(f"parameter {key}={value!r} in {spec!r} is not a number") from None
    return name, params


_POLYGON_KEYS = {"h": float, "resolution": int, "corner_ratio": float, "corner_layers": int}


def _polygon_spec(rest: str) -> tuple[Path, dict]:
    """``FILE[,key=value,...]``: the file (which may itself hold commas) and the mesh parameters."""
    if Path(rest).is_file():
        return Path(rest), {}
    match = re.fullmatch(r"(?P<file>.*?)(?P<params>(?:,\s*(?:" + "|".join(_POLYGON_KEYS) + r")\s*=[^,]*)*)", rest)
    stray = re.search(r",\s*([A-Za-z_]\w*)\s*=[^,]*$", match["file"])
    if stray and not Path(match["file"]).is_file():  # a key=value that is no polygon parameter
        raise ShapeSpecError(
            f"polygon:{rest}: unknown parameter {stray.group(1)!r}; polygon:FILE accepts {', '.join(_POLYGON_KEYS)}"
        )
    params: dict = {}
    for item in filter(None, (t.strip() for t in match["params"].split(","))):
        key, _, value = (x.strip() for x in item.partition("="))
        kind = _POLYGON_KEYS[key]
        try:
            params[key] = kind(value)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise ShapeSpecError(f"parameter {key}={value!r} of polygon:{rest} is not {what}") from None
    return Path(match["file"]), params


def shape_from_spec(spec: str, *, h: float | None = None, resolution: int | None = None) -> Shape:
    """Build a built-in shape from its spec; ``h``/``resolution`` apply unless the spec sets them.

    ``polygon:FILE`` is the polygon whose vertices ``FILE`` lists (one ``x y`` per line), graded
    toward its singular corners; ``polygon:FILE,corner_ratio=0.4,corner_layers=20`` sets the
    grading (see :func:`~shapedna.geometry.meshing.polygon.polygon_mesh`; ``corner_layers=0``: none),
    and ``h``/``resolution`` may be given there too.
    """
    if spec.lower().startswith("polygon:"):
        from .meshing.polygon import polygon_mesh, read_polygon

        file, params = _polygon_spec(spec.split(":", 1)[1])
        params.setdefault("h", h)
        params.setdefault("resolution", resolution)
        return polygon_mesh(read_polygon(file), **params, name=f"polygon:{file}")
    name, params = parse_shape_spec(spec)
    params.setdefault("h", h)
    params.setdefault("resolution", resolution)
    return SHAPES[name].builder(**params)
