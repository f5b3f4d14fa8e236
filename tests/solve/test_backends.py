"""The factorization backends: which one ``"auto"`` takes, and the supernodal CHOLMOD against the others.

scikit-sparse (extra ``cholmod``) builds against the system's SuiteSparse; ``.ci/run`` installs both,
and with ``SHAPEDNA_REQUIRE_SERVERS=1`` its absence fails these tests instead of skipping them.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from shapedna import compute_spectrum
from shapedna.geometry.meshing.polyhedra import box_tet_mesh
from shapedna.solve.backends import SUPERNODAL_FROM, factorize, resolve_backend

from ..servers import unavailable


@pytest.fixture(scope="module")
def cholmod():
    try:
        import sksparse.cholmod as module
    except ImportError:
        unavailable("scikit-sparse is not installed (pip install 'shapedna[cholmod]' after libsuitesparse-dev)")
    return module


def test_auto_takes_cholmod_and_it_is_supernodal_only_for_large_matrices(cholmod):
    assert resolve_backend("auto") == "cholmod"
    assert resolve_backend("superlu") == "superlu"
    with pytest.raises(ValueError, match="unknown solver backend"):
        resolve_backend("mumps")


@pytest.mark.parametrize(("n", "mode"), [(3, "simplicial"), (SUPERNODAL_FROM + 10, "supernodal")])
def test_cholmod_refuses_an_indefinite_matrix_simplicial_or_supernodal(cholmod, monkeypatch, n, mode):
    # the simplicial LDLᵀ (small matrices) factorizes an indefinite matrix on: its pivots are checked;
    # the supernodal LLᵀ stops at the negative pivot.  NaN entries are refused before either.
    modes = []
    real = cholmod.cholesky
    monkeypatch.setattr(cholmod, "cholesky", lambda m, **kw: modes.append(kw["mode"]) or real(m, **kw))
    d = np.ones(n)
    d[n // 2] = -1.0
    with pytest.raises(ValueError, match="not positive definite"):
        factorize(sp.csr_array(sp.diags(d)), "cholmod")
    d[n // 2] = 0.0  # a zero pivot too
    with pytest.raises(ValueError, match="not positive definite"):
        factorize(sp.csr_array(sp.diags(d)), "cholmod")
    assert modes == [mode, mode]
    d[n // 2] = 1.0
    assert np.array_equal(factorize(sp.csr_array(sp.diags(d)), "cholmod").solve(d), np.ones(n))
    d[n // 2] = np.nan
    for backend in ("cholmod", "superlu"):
        with pytest.raises(ValueError, match="NaN or infinite"):
            factorize(sp.csr_array(sp.diags(d)), backend)


def test_cholmod_solves_blocks_to_the_conditioning_of_the_matrix(cholmod):
    rng = np.random.default_rng(0)
    lap = sp.diags([-np.ones(399), 2.0 * np.ones(400) + 1e-3, -np.ones(399)], [-1, 0, 1]).tocsr()
    x = rng.uniform(-1, 1, (400, 8))
    got = factorize(lap, "cholmod").solve(np.asfortranarray(lap @ x))
    cond = 4.0 / 1e-3  # λmax / λmin of the shifted path Laplacian
    assert np.abs(got - x).max() <= 10 * cond * np.finfo(float).eps * np.abs(x).max()


def test_solid_spectrum_is_the_same_with_every_backend(cholmod):
    """P1 on a tetrahedral cube (17k non-zeros, and 140k at n = 16): the eigenvalues of each backend agree
    to 1e-10 of λ_k, the bar the iteration's residual tolerance (1e-6, squared over the gap) keeps."""
    for n in (8, 16):
        mesh = box_tet_mesh(n=n)
        spectra = {be: compute_spectrum(mesh, k=20, degree=1, backend=be) for be in ("cholmod", "cholespy", "superlu")}
        ref = spectra["superlu"].eigenvalues
        for be, spec in spectra.items():
            assert spec.solver.backend == be
            assert np.abs(spec.eigenvalues - ref).max() <= 1e-10 * ref[-1]


def test_prefaulted_basis_gives_the_same_eigenpairs_bit_for_bit(monkeypatch):
    """The basis whose pages a helper thread touched (while a factorization would run) is only memory:
    the iteration on it returns exactly what it returns on fresh arrays."""
    from shapedna.solve import lanczos
    from shapedna.solve.lanczos import BasisMemory, basis_capacity, block_lanczos

    monkeypatch.setattr(lanczos, "PREFAULT_FROM", 0)  # the thread even for this small basis
    # NaN where the pages are touched: a column read before it is written would show in the result
    monkeypatch.setattr(lanczos.BasisMemory, "_touch", lambda self: (self.v.fill(np.nan), self.bv.fill(np.nan)))
    n = 3000
    lap = sp.diags([-np.ones(n - 1), 2.0 * np.ones(n) + 1e-4, -np.ones(n - 1)], [-1, 0, 1]).tocsc()
    mass = sp.identity(n, format="csr")
    fac = factorize(lap, "superlu")
    kw = {"block": 6, "basis": 60, "tol": 1e-8, "seed": 2}
    memory = BasisMemory(n, basis_capacity(n, 12, block=6, basis=60))
    assert memory.prefaulting
    fresh = block_lanczos(fac.solve, mass, 12, **kw)
    made = []
    real = lanczos.BasisMemory.__init__
    monkeypatch.setattr(lanczos.BasisMemory, "__init__", lambda self, *a, **k: made.append(a) or real(self, *a, **k))
    v, bv = memory.arrays()
    assert np.isnan(v).all() and np.isnan(bv).all()  # the thread touched every page
    reused = block_lanczos(fac.solve, mass, 12, memory=memory, **kw)
    assert made == []  # the iteration used the memory it was given
    assert fresh.converged and np.array_equal(fresh.nu, reused.nu)
    exact = 1.0 / (2.0 + 1e-4 - 2.0 * np.cos(np.pi * np.arange(1, 13) / (n + 1)))  # ν = 1/λ of the path
    np.testing.assert_allclose(np.sort(fresh.nu)[::-1], exact, rtol=1e-10)


def test_cholmod_orders_surfaces_by_amd_and_solves_the_same(cholmod):
    """dim=2 takes AMD (cheaper to compute on surfaces, measured), anything else CHOLMOD's default; both solve
    the shifted torus matrix to its conditioning, and the spectra agree to the iteration's 1e-10 of λ_k."""
    from shapedna.fem.discretize import discretize
    from shapedna.geometry.meshing.polyhedra import torus_mesh
    from shapedna.solve.backends import CHOLMOD_ORDERING
    from shapedna.solve.eigen import smallest_eigenpairs

    assert CHOLMOD_ORDERING == {2: "amd"}
    a, b, _ = discretize(torus_mesh(resolution=14), 2)
    m = (a + 0.1 * b).tocsr()
    x = np.random.default_rng(1).uniform(-1, 1, (m.shape[0], 4))
    rhs = np.asfortranarray(m @ x)
    for dim in (2, 3, None):
        assert np.abs(factorize(m, "cholmod", dim=dim).solve(rhs) - x).max() < 1e-9
    surface = smallest_eigenpairs(a, b, 30, backend="cholmod", dim=2).eigenvalues
    default = smallest_eigenpairs(a, b, 30, backend="cholmod").eigenvalues
    assert np.abs(surface - default).max() <= 1e-10 * default[-1]


@pytest.mark.parametrize(("n", "backend", "hidden"), [(7, "auto", False), (14, "superlu", False), (14, "auto", True)])
def test_first_and_second_solve_of_a_fresh_process_agree_bit_for_bit(n, backend, hidden):
    """The BLAS thread limit covers only libraries loaded when it is set: every backend's (and the dense
    path's) library is loaded before, so a fresh process's first spectrum equals its second, bit for bit —
    the dense path (7), SuperLU asked for (14), and SuperLU as what "auto" falls back to without the extras."""
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "import shapedna.solve.backends as backends\n"
        "from shapedna import compute_spectrum\n"
        "from shapedna.geometry.meshing.polyhedra import box_tet_mesh\n"
        f"if {hidden}:\n"
        "    backends.available = lambda module: False\n"
        f"m = box_tet_mesh(n={n})\n"
        f"a, b = (compute_spectrum(m, k=20, backend={backend!r}) for _ in range(2))\n"
        f"assert a.solver.backend == {'superlu' if n > 7 else 'lapack'!r}, a.solver.backend\n"
        "assert np.array_equal(a.eigenvalues, b.eigenvalues), np.abs(a.eigenvalues - b.eigenvalues).max()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
