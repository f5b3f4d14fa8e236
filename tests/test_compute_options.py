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


def test_option_groups_give_the_same_bits_as_the_flat_keywords():
    from shapedna import DiscretizationOptions, ReadOptions, SolverOptions

    flat = compute_spectrum("torus", k=8, degree=2, resolution=5, quadrature_degree=8, backend="superlu", seed=3)
    grouped = compute_spectrum(
        "torus",
        k=8,
        degree=2,
        read=ReadOptions(resolution=5),
        discretization=DiscretizationOptions(quadrature_degree=8),
        solver=SolverOptions(backend="superlu", seed=3),
    )
    assert flat.eigenvalues.tobytes() == grouped.eigenvalues.tobytes()
    assert flat.recipe == grouped.recipe == "read-v4;weld=manifold;resolution=5"


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"read": "ReadOptions()", "h": 0.1}, "read= must be a ReadOptions"),
        ({"read": None, "solver": {"backend": "superlu"}}, "solver= must be a SolverOptions"),
    ],
)
def test_option_groups_must_be_their_type(options, message):
    with pytest.raises(TypeError, match=message):
        compute_spectrum(MISSING, **options)


def test_a_flat_keyword_and_its_group_together_are_a_type_error():
    from shapedna import ReadOptions, SolverOptions

    with pytest.raises(TypeError, match="give h or read=, not both"):
        compute_spectrum(MISSING, read=ReadOptions(), h=0.1)
    with pytest.raises(TypeError, match="give backend, seed or solver=, not both"):
        compute_spectrum(MISSING, solver=SolverOptions(), backend="superlu", seed=1)
    compute_spectrum("sphere", k=3, solver=SolverOptions(), read=ReadOptions(resolution=3), degree=1)  # groups alone


def test_the_recipe_records_every_option_that_changes_the_geometry():
    from shapedna.geometry import ReadOptions
    from shapedna.geometry.read_options import canonical_recipe

    opts = ReadOptions(
        h=0.05,
        resolution=7,
        repair="drop-degenerate",
        height_scale=0.2,
        weld="all",
        unit="mm",
        heal=1e-4,
        solid=True,
        allow_nonmanifold=True,
    )
    text = opts.recipe()
    assert text == (
        "read-v4;weld=all;repair=drop-degenerate;heal=0.0001;h=0.05;resolution=7;height-scale=0.2;unit=mm;solid"
    )
    assert ReadOptions.from_recipe(text) == opts.replace(allow_nonmanifold=False)  # a check, not a reading
    assert ReadOptions().recipe() == "read-v4;weld=manifold"
    assert ReadOptions(weld=False, heal=False).recipe() == "read-v4;no-weld;no-heal"
    # older stores: read-v3 kept its weld, repair and heal; read-v2's bare "weld" is today's default
    assert canonical_recipe("read-v3;weld=all;repair=drop-degenerate") == "read-v4;weld=all;repair=drop-degenerate"
    assert canonical_recipe("read-v2;weld") == canonical_recipe("read-v3;weld=manifold") == "read-v4;weld=manifold"
    assert canonical_recipe("read-v2;no-weld") == "read-v4;no-weld"
    assert canonical_recipe("") == canonical_recipe("read-v1;weld") == ""  # unknown: checked by content hash


def test_a_spectrum_is_saved_and_read_by_public_calls(tmp_path):
    import shapedna

    s = compute_spectrum("sphere", k=6, degree=2, resolution=3, estimate_errors=True)
    for suffix in (".json", ".ev"):
        path = shapedna.write_spectrum(s, tmp_path / f"s{suffix}")
        back = shapedna.read_spectrum(path)
        assert back.eigenvalues.tobytes() == s.eigenvalues.tobytes()  # full precision, bit for bit
        assert back.recipe == s.recipe and (suffix == ".ev" or back.errors.tobytes() == s.errors.tobytes())
    assert "annotations" not in dir(shapedna) and {"read_spectrum", "ReadOptions"} <= set(dir(shapedna))
