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

import math

from ..solve import Spectrum

__all__ = [
    "MAX_BOUNDED_DEGREE",
    "SAFETY",
    "SAFETY_BY_DEGREE",
    "SMOOTH_SAFETY_BY_DEGREE",
    "safety_factor",
    "smooth_geometry",
]

#: κ by element degree for meshes and anything not known to be smooth: the exact eigenvalue is at least
#: ``λ − κ e``.  About 1.5 × the largest ``E/e`` measured, rounded up: P1 1.87 (``pipe.off``), P2 4.69
#: (``spool.off``), P3 125.7 and P4 452 (``pipe.off``, 160 vertices) against λ(P7) on 70 CGAL and shared
#: meshes (``benchmarks/estimate_reliability_high.py``; 24 meshes against λ(P8) gave 1.63 and 3.67 at P1
#: and P2, ``benchmarks/estimate_reliability.py``) — on coarse meshes the step from p to p + 1 can miss
#: most of the error at high degree.  Above P4 nothing was measured: no bound (``safety_factor`` is inf).
SAFETY_BY_DEGREE = {1: 2.8, 2: 7.0, 3: 190.0, 4: 680.0}
#: The highest degree whose estimates bound anything for geometry not known to be smooth: advice and
#: ``--refine`` never go above it there (a spectrum above it could not be decided).
MAX_BOUNDED_DEGREE = max(SAFETY_BY_DEGREE)
#: κ by element degree for smooth exact geometry (built-in parametrized shapes, boxes): 1.5 × the largest
#: ``E/e`` measured on exact spectra (P1 1.34, P2 1.15), rounded up; P2's for every degree above (P3 and P4
#: measured 1.07 and 1.04).
SMOOTH_SAFETY_BY_DEGREE = {1: 2.0, 2: 1.75}
#: κ of a P1 mesh (the default degree and input), for messages.
SAFETY = SAFETY_BY_DEGREE[1]
#: Built-in shapes that are not parametrized but whose eigenfunctions are smooth (right-angled corners).
_SMOOTH_POLYTOPES = ("square", "rectangle", "cube", "box")


def smooth_geometry(spectrum: Spectrum) -> bool:
    """Whether ``spectrum`` is of a geometry whose eigenfunctions are smooth, told by what it records.

    Only a spectrum that records it is not of a polyhedron (``polyhedral`` False, as shapedna
    writes it for every shape it computes) can be smooth, and then its source tells: built-in
    parametrized (and implicit) shapes and the boxes are.  CAD models and B-spline or NURBS
    patches are not: their corners and edges meet at any angle, and a corner that is not a right
    angle makes the eigenfunctions singular (a bilinear patch with a 169° corner: E/e up to 3.85
    at P2).  Meshes, in-memory arrays, files that do not say (``polyhedral`` unknown) and anything
    else get the larger κ — the name of a file alone (an uploaded ``x.json``) never makes a
    spectrum smooth.
    """
    from ..geometry.catalog import SHAPES

    if spectrum.polyhedral is not False:
        return False
    src = spectrum.source
    info = SHAPES.get(src.split(":", 1)[0])
    if info is not None and "/" not in src:
        return info.target.startswith((".parametric.", ".implicit.")) or info.name in _SMOOTH_POLYTOPES
    return False


def safety_factor(degree: int | None, smooth: bool = False) -> float:
    """κ for spectra of element degree ``degree``: 1 for exact spectra, ``inf`` where none was measured.

    Smooth geometry takes P2's value above P2; other geometry has a measured κ up to P4 only, and
    its estimates above bound nothing (``inf``).
    """
    if degree is None:
        return 1.0
    if smooth:
        return SMOOTH_SAFETY_BY_DEGREE.get(int(degree), SMOOTH_SAFETY_BY_DEGREE[2])
    return SAFETY_BY_DEGREE.get(int(degree), math.inf)
