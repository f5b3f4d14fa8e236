"""Assembly of the stiffness and mass matrices of the Laplace–Beltrami operator.

For a cell map with Jacobian ``J`` (``s × d``: 3×2 for a surface in R³, 3×3
for a solid) the metric is ``G = JᵀJ``, the measure ``dA = √det G dξ`` and the
tangential gradient of a basis function ``φ`` is ``J G⁻¹ ∇ξφ``; hence

    A_ij = ∫ ∇ξφ_iᵀ G⁻¹ ∇ξφ_j √det G dξ,     B_ij = ∫ φ_i φ_j √det G dξ.

Everything is vectorized over cells × quadrature points; local matrices go
to a COO array whose conversion to CSR sums the contributions.
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp

from ..errors import DegenerateMeshError
from .dofmap import DofMap
from .lagrange import LagrangeElement
from .mapping import CellMap
from .quadrature import default_quadrature_degree, simplex_quadrature

__all__ = ["assemble_laplace", "curved_local_matrices", "local_matrices", "metric", "scatter"]

logger = logging.getLogger(__name__)


def _gram(jac: np.ndarray) -> np.ndarray:
    """``JᵀJ`` over the last two axes, summed over the rows of ``J`` in order (as ``einsum`` sums them:
    the same bits), one component at a time — ``einsum``'s generic loop took 15 ms for 89k triangles, this 1.1 ms."""
    s_dim, d = jac.shape[-2], jac.shape[-1]
    g = np.empty((*jac.shape[:-2], d, d))
    for a in range(d):
        for b in range(a, d):
            acc = jac[..., 0, a] * jac[..., 0, b]
            for row in range(1, s_dim):
                acc += jac[..., row, a] * jac[..., row, b]
            g[..., a, b] = acc
            if b != a:
                g[..., b, a] = acc
    return g


def metric(jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Area/volume element and inverse metric from Jacobians.

    Parameters
    ----------
    jac : (..., s, d) array

    Returns
    -------
    sqrt_det : (...) array
        ``√det(JᵀJ)``.
    ginv : (..., d, d) array
        ``(JᵀJ)⁻¹``; NaN where the metric is singular.
    """
    g = _gram(jac)
    d = g.shape[-1]
    if d == 1:
        det = g[..., 0, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            ginv = 1.0 / g
    elif d == 2:
        det = g[..., 0, 0] * g[..., 1, 1] - g[..., 0, 1] * g[..., 1, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            ginv = (
                np.stack(
                    [np.stack([g[..., 1, 1], -g[..., 0, 1]], -1), np.stack([-g[..., 1, 0], g[..., 0, 0]], -1)],
                    -2,
                )
                / det[..., None, None]
            )
    elif d == 3:  # the symmetric adjugate: no batched LAPACK calls on millions of 3 × 3 matrices
        g00, g01, g02 = g[..., 0, 0], g[..., 0, 1], g[..., 0, 2]
        g11, g12, g22 = g[..., 1, 1], g[..., 1, 2], g[..., 2, 2]
        c00, c01, c02 = g11 * g22 - g12 * g12, g02 * g12 - g01 * g22, g01 * g12 - g02 * g11
        c11, c12, c22 = g00 * g22 - g02 * g02, g01 * g02 - g00 * g12, g00 * g11 - g01 * g01
        det = g00 * c00 + g01 * c01 + g02 * c02
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_det = np.where(det > 0, 1.0 / det, np.nan)
        rows = (np.stack([c00, c01, c02], -1), np.stack([c01, c11, c12], -1), np.stack([c02, c12, c22], -1))
        ginv = np.stack(rows, -2)
        ginv *= inv_det[..., None, None]
    else:
        det = np.linalg.det(g)
        good = det > 0
        ginv = np.full_like(g, np.nan)
        ginv[good] = np.linalg.inv(g[good])
    return np.sqrt(np.maximum(det, 0.0)), ginv


def _check_measure(sqrt_det: np.ndarray, scale: np.ndarray) -> None:
    per_cell = sqrt_det.reshape(len(sqrt_det), -1).min(axis=1)
    bad = np.flatnonzero(~(per_cell > 1e-12 * scale))
    if len(bad):
        shown = ", ".join(str(i) for i in bad[:5]) + (", ..." if len(bad) > 5 else "")
        raise DegenerateMeshError(
            f"{len(bad)} cells have a (numerically) singular map, i.e. zero area/volume "
            f"(cells {shown}); remove or fix them",
            cells=bad,
        )


def local_matrices(
    element: LagrangeElement, cell_map: CellMap, *, quadrature_degree: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Local stiffness and mass matrices of every cell.

    Parameters
    ----------
    element : LagrangeElement
    cell_map : CellMap
        ``cell_map.ref_dim`` must equal ``element.dim``.
    quadrature_degree : int, optional
        Exact degree of the quadrature.  Affine maps integrate exactly with
        ``2p``; curved maps default to ``2p + 4`` on triangles and ``2p + 2``
        on tetrahedra (the integrand is not polynomial there, so it is a
        margin, not exactness).  On the mapped unit ball ``2p + 2`` moves λ1
        by at most 1e-9 relative against ``2p + 4`` (P1–P5, 0.04–0.7 % of the
        discretization error) at half the assembly time.

    Returns
    -------
    a_loc, b_loc : (m, n_basis, n_basis) arrays
    """
    if cell_map.ref_dim != element.dim:
        raise ValueError(f"map of reference dim {cell_map.ref_dim} with a dim-{element.dim} element")
    p = element.degree
    if cell_map.is_affine:
        rule = simplex_quadrature(element.dim, max(2 * p, quadrature_degree or 0))
        phi, dphi = element.tabulate(rule.points)
        w = rule.weights
        mass_ref = np.einsum("q,qi,qj->ij", w, phi, phi)
        stiff_ref = np.einsum("q,qia,qjb->abij", w, dphi, dphi)
        x, jac = cell_map.evaluate(rule.points[:1])
        sqrt_det, ginv = metric(jac[:, 0])
        _check_measure(sqrt_det, _scale(x[:, 0], jac[:, 0]))
        b_loc = sqrt_det[:, None, None] * mass_ref
        a_loc = np.einsum("m,mab,abij->mij", sqrt_det, ginv, stiff_ref, optimize=True)
    else:
        rule = simplex_quadrature(element.dim, quadrature_degree or default_quadrature_degree(p, element.dim))
        phi, dphi = element.tabulate(rule.points)
        x, jac = cell_map.evaluate(rule.points)
        sqrt_det, ginv = metric(jac)
        _check_measure(sqrt_det, _scale(x, jac))
        a_loc, b_loc = curved_local_matrices(sqrt_det * rule.weights, ginv, phi, dphi)
    a_loc = 0.5 * (a_loc + a_loc.transpose(0, 2, 1))
    return a_loc, b_loc


#: Doubles of the (cells × points × d × n_basis) product per block of curved cells: blocks of a few MB stay
#: in cache, where one product over all cells took 1.1 GB at P4 on 6k curved tetrahedra.
CURVED_BLOCK = 2**21


def curved_local_matrices(
    wdet: np.ndarray, ginv: np.ndarray, phi: np.ndarray, dphi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Local matrices of curved cells from the weighted measure ``(m, q)`` and ``G⁻¹`` ``(m, q, d, d)``.

    ``B = wdet · (φ_i φ_j)`` is one matrix product over all cells; ``A_ij = Σ_{q,a} ∂_aφ_i T_{qaj}`` with
    ``T = wdet G⁻¹ ∇φ`` is one batched product per block of cells (P4 on 6,144 curved tetrahedra with
    216 points each: 0.6 s against 4.7 s for the equivalent optimized ``einsum``, which built 1.1 GB
    intermediates).
    """
    m, q = wdet.shape
    nb, d = dphi.shape[1], dphi.shape[2]
    b_loc = (wdet @ (phi[:, :, None] * phi[:, None, :]).reshape(q, nb * nb)).reshape(m, nb, nb)
    grad = np.ascontiguousarray(dphi.transpose(0, 2, 1))  # (q, d, nb)
    grad_t = np.ascontiguousarray(grad.reshape(q * d, nb).T)  # (nb, q d): rows i, columns (point, direction)
    a_loc = np.empty((m, nb, nb))
    step = max(1, CURVED_BLOCK // (q * d * nb))
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):  # thousands of small products: threads only contend
        for start in range(0, m, step):
            stop = min(m, start + step)
            w = wdet[start:stop, :, None, None] * ginv[start:stop]
            t = w[:, :, :, 0, None] * grad[:, None, 0] + w[:, :, :, 1, None] * grad[:, None, 1]  # T = W ∇φ
            for c in range(2, d):
                t += w[:, :, :, c, None] * grad[:, None, c]
            np.matmul(grad_t, t.reshape(stop - start, q * d, nb), out=a_loc[start:stop])
    return a_loc, b_loc


def _scale(x: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """Per cell ``X |J|^(d-1)``: the rounding level of its measure, the reference for 'numerically zero'.

    ``X`` is the largest coordinate magnitude; relative to it, not to the other cells, so that
    geometrically graded meshes (well-shaped cells 1e-10 the size of the rest) are accepted.
    """
    d = jac.shape[-1]
    size = float(np.max(np.abs(x))) or 1.0
    norms = np.linalg.norm(jac.reshape(len(jac), -1, jac.shape[-2] * d), axis=2).max(axis=1)
    return size * norms ** (d - 1)


def scatter(local: np.ndarray, cell_dofs: np.ndarray, n_dofs: int) -> sp.csr_array:
    """Sum local matrices ``(m, nb, nb)`` into a global CSR array."""
    _m, nb = cell_dofs.shape
    rows = np.repeat(cell_dofs, nb, axis=1).ravel()
    cols = np.tile(cell_dofs, (1, nb)).ravel()
    mat = sp.coo_array((local.ravel(), (rows, cols)), shape=(n_dofs, n_dofs)).tocsr()
    mat.sum_duplicates()
    return mat


def assemble_laplace(
    element: LagrangeElement,
    dofmap: DofMap,
    cell_map: CellMap,
    *,
    quadrature_degree: int | None = None,
) -> tuple[sp.csr_array, sp.csr_array]:
    """Global stiffness matrix A and mass matrix B (no boundary conditions applied).

    Parameters
    ----------
    element : LagrangeElement
    dofmap : DofMap
        Built for the same cells (in the same, sorted, vertex order) as ``cell_map``.
    cell_map : CellMap
    quadrature_degree : int, optional
        See :func:`local_matrices`.

    Returns
    -------
    A, B : scipy.sparse.csr_array
        Symmetric; A is positive semi-definite with ``A @ 1 = 0``, B positive
        definite with ``1ᵀ B 1`` the area (volume).
    """
    if cell_map.n_cells != len(dofmap.cell_dofs):
        raise ValueError("cell map and DOF map describe different numbers of cells")
    a_loc, b_loc = local_matrices(element, cell_map, quadrature_degree=quadrature_degree)
    a = scatter(a_loc, dofmap.cell_dofs, dofmap.n_dofs)
    b = scatter(b_loc, dofmap.cell_dofs, dofmap.n_dofs)
    logger.debug("assembled P%d: %d dofs, nnz(A)=%d", element.degree, dofmap.n_dofs, a.nnz)
    return a, b
