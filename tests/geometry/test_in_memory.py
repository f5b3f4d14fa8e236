"""In-memory meshes: arrays and other libraries' mesh objects give the spectrum of the same mesh read from a file."""

import subprocess
import sys

import numpy as np
import pytest

from shapedna import compute_spectrum, load_shape
from shapedna.errors import UnsupportedShapeError
from shapedna.geometry import TetMesh, TriangleMesh
from shapedna.geometry.io import padded_faces
from shapedna.geometry.mesh_files import write_off
from shapedna.geometry.meshing.polyhedra import box_mesh, icosphere


@pytest.fixture(scope="module")
def sphere(tmp_path_factory):
    """An icosphere, its OFF file, and its spectrum read from that file."""
    mesh = icosphere(resolution=2)
    path = write_off(mesh, tmp_path_factory.mktemp("mem") / "sphere.off")
    return mesh, path, compute_spectrum(path, k=8).eigenvalues


def same_as_file(shape, expected):
    np.testing.assert_allclose(compute_spectrum(shape, k=8).eigenvalues, expected, rtol=1e-12, atol=1e-12)


def test_arrays(sphere):
    mesh, _, expected = sphere
    same_as_file((mesh.points, mesh.cells), expected)
    same_as_file([mesh.points.tolist(), mesh.cells.tolist()], expected)
    shape = load_shape((mesh.points, mesh.cells.astype(float)))
    assert isinstance(shape, TriangleMesh) and shape.source == "(vertices, faces) arrays"


def test_tetrahedra_arrays_give_a_solid():
    box = box_mesh(resolution=2)
    shape = load_shape((box.points, box.cells))
    assert isinstance(shape, TetMesh)
    assert shape.content_hash() == box.content_hash()


def test_arrays_are_welded_like_files(sphere):
    mesh, _, expected = sphere
    points = np.vstack([mesh.points, mesh.points[:1]])
    cells = mesh.cells.copy()
    f = int(np.flatnonzero((cells == 0).any(axis=1))[0])
    cells[f, cells[f] == 0] = len(mesh.points)  # one triangle's corner is the copy of vertex 0
    s = compute_spectrum((points, cells), k=8)
    np.testing.assert_allclose(s.eigenvalues, expected, rtol=1e-10, atol=1e-10)
    assert any(n.startswith("welded 1 coincident vertex") for n in s.notes)
    assert compute_spectrum((points, cells), k=3, weld=False).recipe == "read-v4;no-weld"


def test_trimesh(sphere):
    trimesh = pytest.importorskip("trimesh")
    mesh, _, expected = sphere
    same_as_file(trimesh.Trimesh(mesh.points, mesh.cells, process=False), expected)


def test_lapy(sphere):
    lapy = pytest.importorskip("lapy")
    mesh, _, expected = sphere
    same_as_file(lapy.TriaMesh(mesh.points, mesh.cells), expected)
    box = box_mesh(resolution=2)
    solid = load_shape(lapy.TetMesh(box.points, box.cells))
    assert isinstance(solid, TetMesh) and solid.content_hash() == box.content_hash()


def test_meshio(sphere):
    meshio = pytest.importorskip("meshio")
    mesh, _, expected = sphere
    same_as_file(meshio.Mesh(mesh.points, [("triangle", mesh.cells)]), expected)


def test_pyvista(sphere):
    pv = pytest.importorskip("pyvista")  # not in the 'test' extra (too heavy): runs only where pyvista is installed
    mesh, _, expected = sphere
    faces = np.column_stack([np.full(mesh.n_cells, 3), mesh.cells]).ravel()
    same_as_file(pv.PolyData(mesh.points, faces), expected)


def test_vtk_face_arrays_of_mixed_sizes():
    """The pyvista path's face parsing, without pyvista."""
    groups = padded_faces(np.array([3, 0, 1, 2, 4, 0, 2, 3, 4, 3, 2, 3, 5]))
    assert [g.tolist() for g in groups] == [[[0, 1, 2], [2, 3, 5]], [[0, 2, 3, 4]]]
    assert padded_faces(np.array([3, 0, 1, 2, 3, 1, 2, 3]))[0].tolist() == [[0, 1, 2], [1, 2, 3]]


def test_unsupported_object_lists_what_is_accepted():
    with pytest.raises(UnsupportedShapeError, match=r"trimesh\.Trimesh") as info:
        compute_spectrum(object(), k=3)
    assert isinstance(info.value, TypeError) and "lapy.TriaMesh" in str(info.value)
    with pytest.raises(UnsupportedShapeError, match=r"\(m, 3\) triangles"):
        load_shape((np.zeros((3, 3)), np.zeros((2, 5), int)))


def test_no_mesh_library_is_imported_unless_given():
    code = (
        "import sys, numpy as np, shapedna\n"
        "from shapedna.geometry.meshing.polyhedra import icosphere\n"
        "m = icosphere(resolution=1)\n"
        "shapedna.compute_spectrum((m.points, m.cells), k=3)\n"
        "print(sorted(set(sys.modules) & {'trimesh', 'lapy', 'meshio', 'pyvista', 'vtk'}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_ragged_arrays_are_one_clear_error():
    from shapedna.errors import UnsupportedShapeError

    with pytest.raises(UnsupportedShapeError, match="rows of different lengths"):
        compute_spectrum(([[0, 0, 0], [1, 0]], [[0, 1]]), k=2)


def test_a_trimesh_loaded_from_a_file_keeps_its_name(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    path = tmp_path / "tetra.off"
    path.write_text("OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")
    assert compute_spectrum(trimesh.load(path), k=3).source == f"trimesh.Trimesh of {path}"
    assert compute_spectrum(trimesh.creation.box(), k=3).source == "trimesh.Trimesh"
