"""How an input is read: one :class:`ReadOptions` from the edge to the reader, and its recipe.

Every option that changes the mesh or the geometry a spectrum is computed on is a field here,
and :meth:`ReadOptions.recipe` writes each one that differs from its default into the recipe
stored with the spectrum (``Spectrum.recipe``), so that a store compares like with like: ``db
add`` resumes only inputs read the same way, and ``identify --refine`` reads a stored shape
again as it was read.  Recipes of earlier versions map to today's with the defaults they had
(:func:`canonical_recipe`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from .._options import UNSET, grouped
from .mesh.triangle import REPAIRS
from .mesh.weld import weld_mode

__all__ = ["READ_RECIPE_VERSION", "UNSET", "ReadOptions", "canonical_recipe", "grouped", "read_recipe", "recipe_weld"]

#: The version of how files and in-memory meshes are read (welding, checks, quad splits) and of the
#: recipe's fields; read-v4 records every option below, read-v3 only weld, repair and heal.
READ_RECIPE_VERSION = "read-v4"


@dataclass(frozen=True)
class ReadOptions:
    """How to read an input (``load_shape``, ``compute_spectrum(read=...)``, the CLI's reading options).

    Attributes
    ----------
    h, resolution : optional
        Mesh size of shapes meshed on reading (built-in shapes, NURBS lattices, height-field
        grids, CAD models through gmsh) and TetGen's target edge length for ``solid``.
    repair : str or None
        Repair asked for (see :data:`~shapedna.geometry.mesh.triangle.REPAIRS`).
    height_scale : float
        Height of an image's brightest pixel.
    weld : bool or {"manifold", "all", "none"}
        Weld coincident vertices of meshes (see :mod:`~shapedna.geometry.mesh.weld`); kept as the
        mode's name (``True`` is ``"manifold"``, ``False`` ``"none"``).
    unit : str or None
        CAD models: convert STEP/IGES coordinates to this length unit, or state a BREP file's.
    heal : float, False or None
        CAD models: heal and sew with this tolerance (changes the geometry; noted); ``None``: sew only
        faces that are not sewn, at the file's tolerance; ``False``: never.
    solid : bool
        The solid a closed surface encloses (CAD: gmsh's volume mesh; meshes: TetGen, extra ``solid``).
    allow_nonmanifold : bool
        Accept a non-manifold surface (a check, not a change: not in the recipe).
    cad_time_limit : float or None
        CAD models: seconds OpenCASCADE may take to read the file in its child process before the
        file counts as unreadable (``None``: 300 s; a limit, not a change: not in the recipe).
    """

    h: float | None = None
    resolution: int | None = None
    repair: str | None = None
    height_scale: float = 0.1
    weld: bool | str = True
    unit: str | None = None
    heal: float | bool | None = None
    solid: bool = False
    allow_nonmanifold: bool = False
    cad_time_limit: float | None = None

    def __post_init__(self) -> None:
        if self.cad_time_limit is not None and not float(self.cad_time_limit) > 0:
            raise ValueError(f"the CAD time limit must be positive seconds, got {self.cad_time_limit!r}")
        if self.repair is not None and self.repair not in REPAIRS:
            raise ValueError(f"unknown repair {self.repair!r}; available: {', '.join(REPAIRS)}")
        object.__setattr__(self, "weld", weld_mode(self.weld))  # one spelling: "manifold", "all" or "none"

    def replace(self, **changes: object) -> ReadOptions:
        """A copy with ``changes``."""
        return replace(self, **changes)

    def recipe(self) -> str:
        """The canonical text, e.g. ``"read-v4;weld=manifold;h=0.05;solid"`` (defaults left out but the weld)."""
        parts = [READ_RECIPE_VERSION, "no-weld" if self.weld == "none" else f"weld={self.weld}"]
        if self.repair:
            parts.append(f"repair={self.repair}")
        if self.heal is not None:
            parts.append("no-heal" if self.heal is False else f"heal={float(self.heal)!r}")
        if self.h is not None:
            parts.append(f"h={float(self.h)!r}")
        if self.resolution is not None:
            parts.append(f"resolution={int(self.resolution)}")
        if self.height_scale != 0.1:
            parts.append(f"height-scale={float(self.height_scale)!r}")
        if self.unit is not None:
            parts.append(f"unit={self.unit}")
        if self.solid:
            parts.append("solid")
        return ";".join(parts)

    @classmethod
    def from_recipe(cls, recipe: str) -> ReadOptions:
        """The options a recipe records (any version; fields it does not record take their defaults).

        ``read-v2`` said ``weld`` for every coincident group welded; it maps to today's default
        weld (a valid surface reads the same under both), so that old stores are not re-read
        wholesale.  An empty recipe (stored before recipes) is the defaults.
        """
        kw: dict = {}
        parts = recipe.split(";") if recipe else []
        version = parts[0] if parts and parts[0].startswith("read-") else ""
        for part in parts[1:] if version else parts:
            key, _, value = part.partition("=")
            if part == "no-weld":
                kw["weld"] = False
            elif key == "weld" and value:  # read-v2's bare "weld" (every group welded) is today's default
                kw["weld"] = value
            elif key == "repair":
                kw["repair"] = value
            elif part == "no-heal":
                kw["heal"] = False
            elif key == "heal":
                kw["heal"] = float(value)
            elif key == "h":
                kw["h"] = float(value)
            elif key == "resolution":
                kw["resolution"] = int(value)
            elif key == "height-scale":
                kw["height_scale"] = float(value)
            elif key == "unit":
                kw["unit"] = value
            elif part == "solid":
                kw["solid"] = True
        return cls(**kw)


#: Recipe versions that map to today's (:func:`canonical_recipe`); any other is not trusted.
MAPPED_RECIPE_VERSIONS = ("read-v2", "read-v3", READ_RECIPE_VERSION)


def canonical_recipe(recipe: str) -> str:
    """A stored recipe in today's form; ``""`` for no recipe or one of a version that does not map.

    ``""`` means "read some other way": the store's row is then checked by its content hash.
    """
    if recipe.split(";", 1)[0] not in MAPPED_RECIPE_VERSIONS:
        return ""
    return ReadOptions.from_recipe(recipe).recipe()


def read_recipe(options: ReadOptions | None = None, **flat: object) -> str:
    """The recipe of ``options`` (or of ``ReadOptions(**flat)``), e.g. ``"read-v4;weld=manifold"``."""
    if options is not None and flat:
        raise TypeError("give read options or keywords, not both")
    return (options or ReadOptions(**flat)).recipe()


def recipe_weld(recipe: str) -> bool | str:
    """The ``weld`` argument a stored recipe was read with (kept for callers of read-v3)."""
    return ReadOptions.from_recipe(recipe).weld


READ_OPTION_NAMES = tuple(f.name for f in fields(ReadOptions))
