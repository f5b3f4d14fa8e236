"""compute_spectrum checks its arguments before any work: typed errors with the offending value."""

import numpy as np
import pytest

from shapedna import compute_spectrum

MISSING = "/nonexistent/folder/shape.off"  # loading it would raise FileNotFoundError or a MeshError


@pytest.mark.parametrize(
    ("options", "error", "message"),
    [
        ({"k": 0}, ValueError, "k must be at least 1, got 0"),
        ({"k": -3}, ValueError, "k must be at least 1, got -3"),
        ({"k": 2.5}, TypeError, r"k must be an integer, got 2\.5"),
        ({"k": True}, TypeError, "k must be an integer"),
        ({"degree": "2"}, TypeError, "degree must be an integer, got '2'"),
        ({"degree": 9}, ValueError, "degree must be from 1 to 8, got 9"),
        ({"degree": 0}, ValueError, "degree must be from 1 to 8"),
        ({"bc": "x"}, ValueError, "boundary condition must be one of neumann, dirichlet, got 'x'"),
        ({"bc": None}, TypeError, "boundary condition must be a string"),
        ({"seed": 1.0}, TypeError, "seed must be an integer"),
        ({"seed": -1}, ValueError, "seed must be at least 0"),
        ({"quadrature_degree": "6"}, TypeError, "quadrature_degree must be an integer"),
        ({"quadrature_degree": 0}, ValueError, "quadrature_degree must be at least 1"),
        ({"method": "lapack"}, ValueError, "method must be one of"),
        ({"check": "all"}, ValueError, "check must be one of"),
        ({"backend": "mumps"}, ValueError, "backend must be one of"),
        ({"memory_limit": "lots"}, ValueError, "memory limit must be a size such as 8G"),
        ({"memory_limit": [8]}, TypeError, "memory limit must be a number"),
        ({"degree": 8, "estimate_errors": True}, ValueError, "p must be below 8"),
    ],
)
def test_bad_arguments_are_refused_before_loading(options, error, message):
    with pytest.raises(error, match=message):
        compute_spectrum(MISSING, **options)


def test_numpy_integers_are_integers():
    spec = compute_spectrum("square", resolution=3, k=np.int64(3), degree=np.int32(1), seed=np.uint8(2))
    assert len(spec.eigenvalues) == 3


def test_too_few_dofs_per_eigenvalue_is_said_with_the_mesh_size_that_would_do():
    from shapedna import compute_spectrum

    assert any("8 degrees of freedom for k = 5" in n for n in compute_spectrum("cube", resolution=1, k=5).notes)
    coarse = compute_spectrum("sphere", resolution=3, k=20)  # 92 DOFs for 20 eigenvalues
    note = next(n for n in coarse.notes if "92 degrees of freedom for k = 20" in n)
    finer = float(note.split("mesh size of about ")[1].split()[0])
    fine = compute_spectrum("sphere", h=finer, k=20)  # the estimate from the mean cell size: 200 DOFs, to ~30 %
    assert 0.7 * 200 <= fine.n_dofs <= 1.5 * 200, fine.n_dofs
    assert not any("degrees of freedom for k" in n for n in compute_spectrum("sphere", k=5).notes)
