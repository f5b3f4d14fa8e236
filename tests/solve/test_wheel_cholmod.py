"""The CHOLMOD of cvxopt's wheel, bound through ctypes (backend ``cholmod-wheel``): supernodal, and simplicial
for small surfaces."""

from __future__ import annotations

import subprocess
import sys
import threading

import numpy as np
import pytest
import scipy.sparse as sp

from shapedna import compute_spectrum
from shapedna.solve.backends import SIMPLICIAL_BELOW, factorize
from shapedna.solve.wheel_cholmod import WheelCholesky
from tests.servers import REQUIRED

cvxopt = pytest.importorskip("cvxopt") if not REQUIRED else __import__("cvxopt")


def grid_laplacian(n: int, shift: float = 1e-2) -> sp.csc_matrix:
    one = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    return (sp.kron(one, sp.eye(n)) + sp.kron(sp.eye(n), one) + shift * sp.eye(n * n)).tocsc()


@pytest.mark.parametrize("supernodal", [True, False])
def test_it_solves_vectors_and_blocks_to_rounding(supernodal):
    a = grid_laplacian(120)  # 14,400 unknowns
    assert a.nnz < SIMPLICIAL_BELOW  # as a surface's matrix (dim 2) simplicial, as a solid's supernodal
    fac = factorize(a, "cholmod-wheel", dim=3 if supernodal else 2)
    assert fac.solve.__self__.kind == ("supernodal LLᵀ" if supernodal else "simplicial LLᵀ")
    rng = np.random.default_rng(1)
    b = rng.standard_normal((a.shape[0], 8))
    x = fac.solve(b)
    assert fac.backend == "cholmod-wheel" and x.shape == b.shape and x.flags.c_contiguous
    cond = 8 / 1e-2  # λmax / λmin of the shifted grid Laplacian
    assert np.abs(a @ x - b).max() < 1e3 * np.finfo(float).eps * cond * np.abs(b).max()
    np.testing.assert_array_equal(fac.solve(b[:, 3]), fac.solve(b[:, [3]])[:, 0])
    np.testing.assert_allclose(x, factorize(a, "superlu").solve(b), rtol=0, atol=1e-10 * np.abs(x).max())


@pytest.mark.parametrize("supernodal", [True, False])
def test_a_matrix_that_is_not_positive_definite_is_refused(supernodal):
    # simplicial too: LLᵀ, which stops at the first non-positive pivot (an LDLᵀ would go on)
    a = grid_laplacian(40, shift=-0.5)  # shifted below its smallest eigenvalue
    with pytest.raises(ValueError, match="not positive definite"):
        WheelCholesky(a, supernodal=supernodal)
    d = np.ones(7)
    d[3] = 0.0
    with pytest.raises(ValueError, match="not positive definite"):
        WheelCholesky(sp.csc_matrix(sp.diags(d)), supernodal=supernodal)


def test_two_threads_solve_at_once_and_get_what_one_does():
    a = grid_laplacian(90)
    fac = factorize(a, "cholmod-wheel")
    blocks = [np.random.default_rng(s).standard_normal((a.shape[0], 4)) for s in range(6)]
    alone = [fac.solve(b) for b in blocks]
    out: dict[int, np.ndarray] = {}

    def work(idx: list[int]) -> None:
        for i in idx:
            out[i] = fac.solve(blocks[i])

    threads = [threading.Thread(target=work, args=([0, 2, 4],)), threading.Thread(target=work, args=([1, 3, 5],))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i, x in enumerate(alone):
        np.testing.assert_array_equal(out[i], x)  # each thread has its own workspace: the same digits


def test_the_spectrum_is_superlus_within_rounding():
    wheel = compute_spectrum("sphere", k=20, resolution=12, degree=2, backend="cholmod-wheel", method="block")
    ref = compute_spectrum("sphere", k=20, resolution=12, degree=2, backend="superlu", method="block")
    assert wheel.solver.backend == "cholmod-wheel"
    np.testing.assert_allclose(wheel.eigenvalues, ref.eigenvalues, rtol=0, atol=1e-10 * ref.eigenvalues[-1])
    again = compute_spectrum("sphere", k=20, resolution=12, degree=2, backend="cholmod-wheel", method="block")
    np.testing.assert_array_equal(again.eigenvalues, wheel.eigenvalues)  # run to run: bit for bit


def test_cholmods_blas_is_cvxopts_openblas_not_the_atlas_it_links():
    # through cvxopt's cholmod extension, which lists cvxopt's OpenBLAS first; alone, libcholmod binds ATLAS
    code = (
        "import threadpoolctl\nfrom shapedna.solve.wheel_cholmod import library\nlibrary()\n"
        "print(any('cvxopt.libs' in i['filepath'] and i['internal_api'] == 'openblas' "
        "for i in threadpoolctl.threadpool_info()))"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "True"
