"""Eigenfunctions out: per-vertex values for every degree, in JSON and in mesh files for ParaView."""

import json

import numpy as np
import pytest

from shapedna import compute_spectrum
from shapedna.cli.main import main
from shapedna.errors import SpectrumFormatError
from shapedna.geometry import load_shape
from shapedna.solve.spectrum_io import read_spectrum, write_eigenfunctions, write_spectrum

meshio = pytest.importorskip("meshio")


@pytest.fixture(scope="module")
def sphere():
    """The exact (parametrized) sphere, P3: its λ1 eigenspace is spanned by x, y, z."""
    shape = load_shape("sphere", resolution=3)
    return shape, compute_spectrum(shape, k=5, degree=3, vectors=True)


def linear_fit_residual(points, u):
    """Relative residual of the least-squares fit u ≈ a·x + b."""
    design = np.column_stack([points, np.ones(len(points))])
    coef, *_ = np.linalg.lstsq(design, u, rcond=None)
    return np.linalg.norm(design @ coef - u) / np.linalg.norm(u)


@pytest.mark.parametrize("ext", [".vtu", ".vtk", ".ply"])
def test_mesh_file_round_trip_and_the_first_eigenfunctions_are_linear(sphere, tmp_path, ext):
    shape, spectrum = sphere
    path = write_eigenfunctions(spectrum, shape, tmp_path / f"modes{ext}")
    back = meshio.read(path)
    points, cells = shape.stacked_mesh()
    np.testing.assert_array_equal(back.points, points)
    assert back.cells[0].type == "triangle"
    np.testing.assert_array_equal(back.cells[0].data, cells)
    values = spectrum.vertex_values()
    for j in range(len(spectrum)):
        np.testing.assert_array_equal(back.point_data[f"eigenfunction_{j}"], values[:, j])
    if ext == ".ply":  # no field data in PLY: the eigenvalues are a header comment
        header = path.read_bytes()[:400].decode(errors="replace")
        assert "comment eigenvalues: " + " ".join(repr(float(x)) for x in spectrum.eigenvalues) + "\n" in header
    else:
        np.testing.assert_array_equal(back.field_data["eigenvalues"], spectrum.eigenvalues)
    for j in (1, 2, 3):  # λ1 = 2: linear functions of the coordinates, to the discretization error
        assert linear_fit_residual(back.points, back.point_data[f"eigenfunction_{j}"]) < 1e-3
    assert linear_fit_residual(back.points, back.point_data["eigenfunction_4"]) > 0.5  # λ2 = 6: quadratic


def test_vertex_map_round_trips_through_json_for_p2_and_csv_refuses_vectors(tmp_path):
    spectrum = compute_spectrum("torus", k=4, degree=2, resolution=6, vectors=True)
    assert spectrum.n_dofs > len(spectrum.vertex_dofs)  # P2: more DOFs than vertices
    path = write_spectrum(spectrum, tmp_path / "t.json", eigenvectors=True)
    assert len(json.loads(path.read_text())["vertex_dofs"]) == len(spectrum.vertex_dofs)
    np.testing.assert_array_equal(read_spectrum(path).vertex_values(), spectrum.vertex_values())
    with pytest.raises(SpectrumFormatError, match="CSV holds eigenvalues only"):
        write_spectrum(spectrum, tmp_path / "t.csv", eigenvectors=True)
    with pytest.raises(ValueError, match="another shape"):
        write_eigenfunctions(spectrum, load_shape("torus", resolution=7), tmp_path / "t.vtu")


def test_cli_writes_a_solid_to_vtu_and_refuses_before_computing(tmp_path, capsys):
    out = tmp_path / "modes.vtu"
    assert main(["spectrum", "cube", "--resolution", "3", "-p", "2", "-k", "4", "--vectors", "-o", str(out)]) == 0
    back = meshio.read(out)
    assert back.cells[0].type == "tetra" and len(back.field_data["eigenvalues"]) == 4
    assert np.ptp(back.point_data["eigenfunction_1"]) > 0
    capsys.readouterr()
    for argv, message in (
        (["--vectors", "-o", str(tmp_path / "s.csv")], "CSV holds eigenvalues only"),
        (["-o", str(out)], "add --vectors"),
    ):
        assert main(["spectrum", "sphere", "-k", "4", *argv]) == 1
        captured = capsys.readouterr()
        assert message in captured.err and "DOFs" not in captured.out  # nothing was computed
    with pytest.raises(SystemExit) as usage:  # a file ending no writer takes is a usage error (exit 2)
        main(["spectrum", "sphere", "-k", "4", "--vectors", "-o", str(tmp_path / "s.txt")])
    assert usage.value.code == 2 and ".vtu, .vtk, .ply" in capsys.readouterr().err
    assert main(["spectrum", "cube", "--vectors", "-o", str(tmp_path / "c.ply")]) == 1
    assert "PLY holds surfaces" in capsys.readouterr().err
