"""Length units of CAD files: what a STEP or IGES file declares, and OpenCASCADE's names for them.

STEP declares its length unit in a ``LENGTH_UNIT`` entity (``SI_UNIT(.MILLI.,.METRE.)`` or a
``CONVERSION_BASED_UNIT('INCH', …)``); IGES in field 14 of its global section (the unit flag).
BREP files carry no unit.  Units are named as here: ``mm``, ``cm``, ``m``, ``um``, ``km``,
``inch``, ``ft``, ``mil``.
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = [
    "UNITS",
    "UNIT_NOTE",
    "canonical_unit",
    "file_tolerance",
    "file_unit",
    "in_unit",
    "occ_unit",
    "unit_of_notes",
]

#: Millimetres per unit.
_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "um": 1e-3, "km": 1e6, "inch": 25.4, "ft": 304.8, "mil": 0.0254}

#: Notes that record the length unit start with this (``"length unit: mm (declared in the file)"``).
UNIT_NOTE = "length unit: "

#: shapedna's unit names → OpenCASCADE's (``Geometry.OCCTargetUnit``).
UNITS = {"mm": "MM", "cm": "CM", "m": "M", "um": "UM", "km": "KM", "inch": "INCH", "ft": "FT", "mil": "MIL"}
_ALIASES = {
    "in": "inch",
    "inches": "inch",
    "foot": "ft",
    "feet": "ft",
    "millimetre": "mm",
    "millimeter": "mm",
    "metre": "m",
    "meter": "m",
    "micron": "um",
    "µm": "um",
}
_SI_PREFIX = {"$": "m", ".MILLI.": "mm", ".CENTI.": "cm", ".MICRO.": "um", ".KILO.": "km"}
_CONVERSION = {"INCH": "inch", "FOOT": "ft", "MIL": "mil", "MILLIMETRE": "mm", "METRE": "m"}
#: IGES global parameter 14 (unit flag) → unit.
_IGES_FLAGS = {1: "inch", 2: "mm", 4: "ft", 6: "m", 7: "km", 8: "mil", 9: "um", 10: "cm"}


def unit_of_notes(notes: tuple[str, ...] | list[str]) -> str | None:
    """The length unit recorded in a shape's or spectrum's notes (None: unknown or not recorded)."""
    for note in notes:
        if note.startswith(UNIT_NOTE):
            word = note[len(UNIT_NOTE) :].split()[0]
            return None if word == "unknown" else word
    return None


def occ_unit(unit: str) -> str:
    """OpenCASCADE's name of ``unit`` (``"mm"`` → ``"MM"``); ValueError for an unknown unit."""
    name = _ALIASES.get(unit.strip().lower(), unit.strip().lower())
    if name not in UNITS:
        raise ValueError(f"unknown length unit {unit!r}; known: {', '.join(UNITS)}")
    return UNITS[name]


def canonical_unit(unit: str) -> str:
    """shapedna's name of ``unit`` (``"INCH"`` → ``"inch"``); ValueError for an unknown unit."""
    occ = occ_unit(unit)
    return next(k for k, v in UNITS.items() if v == occ)


def file_unit(path: Path) -> str | None:
    """The length unit the CAD file declares, or None (BREP files, or no declaration found)."""
    suffix = path.suffix.lower()
    if suffix in (".step", ".stp"):
        return _step_unit(path.read_text(errors="replace"))
    if suffix in (".iges", ".igs"):
        return _iges_unit(path.read_text(errors="replace"))
    return None


def _step_unit(text: str) -> str | None:
    for entity in re.findall(r"=\s*\(([^;]*?LENGTH_UNIT\s*\(\s*\)[^;]*?)\)\s*;", text):
        si = re.search(r"SI_UNIT\s*\(\s*(\$|\.\w+\.)\s*,\s*\.METRE\.\s*\)", entity)
        if si:
            return _SI_PREFIX.get(si.group(1))
        conv = re.search(r"CONVERSION_BASED_UNIT\s*\(\s*'([^']*)'", entity)
        if conv:
            return _CONVERSION.get(conv.group(1).strip().upper())
    return None


def in_unit(value: float, unit: str, target: str) -> float:
    """``value`` in ``unit`` expressed in ``target`` (either name: shapedna's or OpenCASCADE's)."""
    return value * _MM[canonical_unit(unit)] / _MM[canonical_unit(target)]


def file_tolerance(path: Path) -> float | None:
    """The geometric tolerance a CAD file states, in the file's own length unit (None: none stated).

    IGES: the global section's "minimum user-intended resolution" (field 19); STEP: the
    ``UNCERTAINTY_MEASURE_WITH_UNIT`` of its length (``distance_accuracy_value``).  BREP files state none.
    """
    suffix = path.suffix.lower()
    try:
        if suffix in (".step", ".stp"):
            m = re.search(
                r"UNCERTAINTY_MEASURE_WITH_UNIT\s*\(\s*LENGTH_MEASURE\s*\(\s*([-+0-9.Ee]+)\s*\)",
                path.read_text(errors="replace"),
            )
            value = float(m.group(1)) if m else None
        elif suffix in (".iges", ".igs"):
            fields = _iges_global(path.read_text(errors="replace"), 19)
            value = float(fields[18].replace("D", "E")) if len(fields) > 18 and fields[18] else None
        else:
            value = None
    except (OSError, ValueError):
        return None
    return value if value is not None and value > 0 and value < float("inf") else None


def _iges_unit(text: str) -> str | None:
    fields = _iges_global(text, 14)
    try:
        return _IGES_FLAGS.get(int(float(fields[13])))
    except (IndexError, ValueError):
        return None


def _iges_global(text: str, count: int) -> list[str]:
    """The first ``count`` fields of an IGES file's global section (Hollerith strings decoded)."""
    glob = "".join(line[:72] for line in text.splitlines() if len(line) >= 73 and line[72] == "G")
    if not glob:
        return []
    delim = glob[2] if glob.startswith("1H") else ","
    fields, i, cur = [], 0, ""
    while i < len(glob) and len(fields) < count:
        m = re.match(r"\s*(\d+)H", glob[i:])
        if m and not cur.strip():  # a Hollerith string: n characters after the H
            n, start = int(m.group(1)), i + m.end()
            cur, i = glob[start : start + n], start + n
            continue
        ch = glob[i]
        if ch in (delim, ";"):
            fields.append(cur.strip())
            cur = ""
        else:
            cur += ch
        i += 1
    return fields
