import numpy as np
import pytest
import scipy.linalg as sla

from shapedna.fem import AffineSimplexMap, assemble_laplace, build_dofmap, lagrange_element
from shapedna.fem.discretize import discretize
from shapedna.geometry.meshing.polyhedra import disk_mesh, icosphere, square_mesh, torus_mesh

MESHES = {
    "square": square_mesh(resolution=3),
    "sphere": icosphere(resolution=1),
    "torus": torus_mesh(resolution=5),
    "disk": disk_mesh(resolution=3),
}


@pytest.mark.parametrize("p", [1, 2, 3, 4])
@pytest.mark.parametrize("name", MESHES)
def test_matrix_properties(name, p):
    mesh = MESHES[name]
    a, b, _ = discretize(mesh, p)
    ones = np.ones(a.shape[0])
    scale = abs(a).sum(axis=0).max()
    assert np.abs(a @ ones).max() < 1e-12 * scale
    assert abs(a - a.T).max() < 1e-14 * scale
    assert abs(b - b.T).max() < 1e-15 * abs(b).max()
    assert b.sum() == pytest.approx(mesh.area, rel=1e-13)
    ad, bd = a.toarray(), b.toarray()
    lam = sla.eigvalsh(ad, bd)
    assert lam[0] > -1e-9 * lam[-1]  # A positive semi-definite
    assert np.sum(lam < 1e-9 * lam[-1]) == mesh.n_components  # kernel = constants per component
    assert sla.eigvalsh(bd)[0] > 0  # B positive definite


class _CurvedView:
    """The affine map presented as a general (non-affine) one, to test the quadrature path."""

    is_affine = False

    def __init__(self, inner):
        self.inner = inner
        self.ref_dim, self.space_dim, self.n_cells = inner.ref_dim, inner.space_dim, inner.n_cells

    def evaluate(self, ref):
        return self.inner.evaluate(ref)


@pytest.mark.parametrize("p", [1, 2, 3])
def test_quadrature_path_equals_exact_reference_integrals(p):
    mesh = MESHES["torus"]
    el = lagrange_element(2, p)
    dm = build_dofmap(mesh.n_points, mesh.cells, el)
    affine = AffineSimplexMap(mesh.points, dm.cells)
    a1, b1 = assemble_laplace(el, dm, affine)
    a2, b2 = assemble_laplace(el, dm, _CurvedView(affine), quadrature_degree=2 * p)
    assert abs(a1 - a2).max() < 1e-12 * abs(a1).max()
    assert abs(b1 - b2).max() < 1e-13 * abs(b1).max()


def test_p1_stiffness_is_the_cotangent_laplacian():
    mesh = MESHES["sphere"]
    a, _, dm = discretize(mesh, 1)
    p = mesh.points
    ref = np.zeros((mesh.n_points, mesh.n_points))
    for i, j, k in mesh.cells:
        for u, v, w in ((i, j, k), (j, k, i), (k, i, j)):
            e1, e2 = p[u] - p[w], p[v] - p[w]
            cot = np.dot(e1, e2) / np.linalg.norm(np.cross(e1, e2))
            ref[u, v] -= 0.5 * cot
            ref[v, u] -= 0.5 * cot
    np.fill_diagonal(ref, -ref.sum(axis=1))
    vd = dm.vertex_dofs
    np.testing.assert_allclose(a.toarray()[np.ix_(vd, vd)], ref, atol=1e-12)


@pytest.mark.parametrize(("d", "p"), [(2, 3), (3, 1), (3, 4)])
def test_curved_cell_products_equal_the_defining_sums(d, p, monkeypatch):
    """The blocked matrix products of curved cells are the sums A_ij = Σ_q w |J| ∇φ_iᵀ G⁻¹ ∇φ_j and
    B_ij = Σ_q w |J| φ_i φ_j, to rounding (blocks of 3 of the 7 cells: two full blocks and a partial one)."""
    from shapedna.fem import assemble
    from shapedna.fem.lagrange import lagrange_element
    from shapedna.fem.quadrature import simplex_quadrature

    el = lagrange_element(d, p)
    rule = simplex_quadrature(d, 2 * p + 2)
    phi, dphi = el.tabulate(rule.points)
    monkeypatch.setattr(assemble, "CURVED_BLOCK", 3 * rule.n_points * d * el.n_basis)  # 3 cells per block
    rng = np.random.default_rng(p)
    m, q = 7, rule.n_points
    wdet = rng.uniform(0.5, 2.0, (m, q))
    half = rng.standard_normal((m, q, d, d))
    ginv = half @ half.transpose(0, 1, 3, 2) + d * np.eye(d)  # symmetric positive definite, as G⁻¹ is
    a, b = assemble.curved_local_matrices(wdet, ginv, phi, dphi)
    a_ref = np.einsum("mq,qia,mqab,qjb->mij", wdet, dphi, ginv, dphi)
    b_ref = np.einsum("mq,qi,qj->mij", wdet, phi, phi)
    np.testing.assert_allclose(a, a_ref, rtol=1e-13, atol=1e-13 * np.abs(a_ref).max())
    np.testing.assert_allclose(b, b_ref, rtol=1e-13, atol=1e-13 * np.abs(b_ref).max())
