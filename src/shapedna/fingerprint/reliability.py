"""How far the error estimates can be trusted: the safety factor κ of the same-shape rule.

``e = λ(P_p) − λ(P_{p+1})`` underestimates the true error ``E = λ(P_p) − Λ`` (the
degree-(p+1) value is above Λ too); the rule assumes ``E ≤ κ e``.  κ is measured,
not chosen: ``benchmarks/estimate_reliability.py`` computes ``E/e`` on exact
spectra (sphere, square, disk, O-grid disk, hemisphere) and on real meshes
against P4–P8 references (``benchmarks/results/estimate-reliability.md``).  On
smooth geometry the estimates are good to a few percent; on meshes with sharp
vertices the eigenfunctions are singular, raising the degree on fixed cells
converges slowly, and ``E/e`` reaches 3.67 at P2.
"""

from __future__ import annotations

from ..solve import Spectrum

__all__ = ["SAFETY", "SAFETY_BY_DEGREE", "SMOOTH_SAFETY_BY_DEGREE", "safety_factor", "smooth_geometry"]

#: κ by element degree for meshes and anything not known to be smooth: the exact eigenvalue is at least
#: ``λ − κ e``.  About 1.4–1.5 × the largest ``E/e`` measured (``benchmarks/estimate_reliability.py``:
#: P1 1.63, P2 3.67 — real meshes with sharp vertices, against λ(P8) references), rounded up.
SAFETY_BY_DEGREE = {1: 2.5, 2: 5.0}
#: κ by element degree for smooth exact geometry (built-in parametrized shapes, boxes, B-spline/NURBS
#: patches): 1.5 × the largest ``E/e`` measured on exact spectra (P1 1.34, P2 1.15), rounded up.
SMOOTH_SAFETY_BY_DEGREE = {1: 2.0, 2: 1.75}
#: κ of a P1 mesh (the default degree and input), for messages.
SAFETY = SAFETY_BY_DEGREE[1]
#: Built-in shapes that are not parametrized but whose eigenfunctions are smooth (right-angled corners).
_SMOOTH_POLYTOPES = ("square", "rectangle", "cube", "box")


def smooth_geometry(spectrum: Spectrum) -> bool:
    """Whether ``spectrum`` is of a geometry whose eigenfunctions are smooth, told by what it records.

    Only a spectrum that records it is not of a polyhedron (``polyhedral`` False, as shapedna
    writes it for every shape it computes) can be smooth, and then its source tells: built-in
    parametrized (and implicit) shapes, the boxes, B-spline and NURBS patches are; CAD models
    (their edges and corners can make eigenfunctions singular) are not.  Meshes, in-memory
    arrays, files that do not say (``polyhedral`` unknown) and anything else get the larger κ —
    the name of a file alone (an uploaded ``x.json``) never makes a spectrum smooth.
    """
    from ..geometry.catalog import SHAPES

    if spectrum.polyhedral is not False:
        return False
    src = spectrum.source
    info = SHAPES.get(src.split(":", 1)[0])
    if info is not None and "/" not in src:
        return info.target.startswith((".parametric.", ".implicit.")) or info.name in _SMOOTH_POLYTOPES
    return src.startswith("random-bspline") or src.lower().endswith((".json", ".3dm"))


def safety_factor(degree: int | None, smooth: bool = False) -> float:
    """κ for spectra of element degree ``degree`` (degrees above 2 take the P2 value; exact spectra need none)."""
    if degree is None:
        return 1.0
    table = SMOOTH_SAFETY_BY_DEGREE if smooth else SAFETY_BY_DEGREE
    return table.get(int(degree), table[2])
