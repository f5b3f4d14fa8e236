"""What ``identify --refine`` recomputes when the error bounds are too wide to decide.

An *undetermined* decision (:func:`~shapedna.fingerprint.decide`) names the factor by
which the error budgets must shrink.  Two ways shrink them on the same surface:

* **a higher degree on the same cells** — cheap, and enough on smooth surfaces and
  fine meshes (the error falls like ``(λh²)^p``);
* **midpoint subdivision of a mesh** — the same polyhedral surface with cells half as
  long, hence the same exact spectrum; meshes are raised to P2 at most and then subdivided, since
  their estimates are reliable to κ = 7 at P2 but only to κ = 190 at P3.  Meshes with sharp vertices (CAD tessellations:
  spool, pinion, rotor in CGAL's collection) have singular eigenfunctions, and raising the
  degree on their few large cells converges slowly: at k = 30 P2 → P3 cut the largest
  relative estimate of ``pinion.off`` only from 0.14 to 0.10, one subdivision at P3 to 0.004
  (``benchmarks/results/identification-cgal.md``).

:func:`refinement_steps` lists the recomputations in that order, cheapest first, each
within a DOF limit; ``identify --refine`` tries them until the rule decides.
"""

from __future__ import annotations

from .reliability import MAX_BOUNDED_DEGREE

__all__ = ["REFINE_DOF_LIMIT", "refinement_steps"]

#: The most DOFs one recomputed spectrum of ``--refine`` may have (P3: about 3 GB and 2 minutes with SuperLU).
REFINE_DOF_LIMIT = 500_000
#: The highest degree ``--refine`` raises a mesh to before subdividing it: the safety factor κ of mesh
#: estimates is 5 at P2 and 190 at P3 (:data:`~shapedna.fingerprint.reliability.SAFETY_BY_DEGREE`), so a
#: finer P2 mesh narrows the bounds where P3 widens them.
MESH_REFINE_DEGREE = 2


def refinement_steps(
    degree: int,
    n_dofs: int,
    *,
    dim: int = 2,
    subdividable: bool = False,
    predicted: int | None = None,
    dof_limit: int = REFINE_DOF_LIMIT,
    smooth: bool = False,
) -> list[tuple[int, int]]:
    """The recomputations to try, cheapest first: ``(degree, subdivision levels)``.

    Parameters
    ----------
    degree : int
        The degree the spectra were computed at.
    n_dofs : int
        Their number of DOFs (the larger of the two spectra's).
    dim : int
        Cell dimension (2 surfaces, 3 solids): DOFs grow like ``q^dim`` with the degree.
    subdividable : bool
        Both shapes are meshes whose midpoint subdivision is the same surface.
    predicted : int, optional
        The degree the decision's resolution predicts would decide
        (``Decision.resolution["degree"]``); used when it is one or two above ``degree``.
    dof_limit : int
        Steps predicted to need more DOFs are left out.
    smooth : bool
        Both are of smooth geometry (:func:`~shapedna.fingerprint.reliability.smooth_geometry`); else no
        step goes above :data:`~shapedna.fingerprint.reliability.MAX_BOUNDED_DEGREE`, whose estimates
        are the last that bound anything.

    Returns
    -------
    list of (int, int)
        The predicted degree (else one up) on the same cells — for ``subdividable``
        meshes at most :data:`MESH_REFINE_DEGREE`, then that degree on cells subdivided
        once and twice; each step's DOFs are predicted as ``n_dofs · (q/p)^dim · 2^(dim·levels)``.
    """
    q = predicted if predicted is not None and degree < predicted <= degree + 2 else degree + 1
    if subdividable:  # meshes: their estimates are reliable to P2 (κ 7; 190 at P3), so subdivide there
        q = min(q, MESH_REFINE_DEGREE)
        steps = ([(q, 0)] if q > degree else []) + [(q, 1), (q, 2)]
    else:
        q = q if smooth else min(q, MAX_BOUNDED_DEGREE)
        steps = [(q, 0)] if q > degree else []
    grow = (q / max(degree, 1)) ** dim
    return [(d, lev) for d, lev in steps if n_dofs * grow * 2 ** (dim * lev) <= dof_limit]
