"""Mesh files: the native OFF reader (all its variants) and meshio formats."""

import numpy as np
import pytest

from shapedna import MeshFormatError, compute_spectrum, read_mesh
from shapedna.geometry.meshing.polyhedra import icosphere

CUBE_PTS = "-1 -1 -1\n-1 1 -1\n1 1 -1\n1 -1 -1\n-1 -1 1\n-1 1 1\n1 1 1\n1 -1 1\n"
CUBE_QUADS = "4 0 3 7 4\n4 3 2 6 7\n4 2 1 5 6\n4 1 0 4 5\n4 4 7 6 5\n4 0 1 2 3\n"


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_off_with_comments_counts_on_header_line_and_quads(tmp_path):
    text = "# a comment\nOFF 8 6 0 # counts here\n\n" + CUBE_PTS + "# faces follow\n" + CUBE_QUADS
    m = read_mesh(write(tmp_path, "cube.off", text))
    assert m.n_cells == 12 and m.is_closed and m.euler_characteristic == 2
    assert m.area == pytest.approx(24.0)
    assert any("quads" in n for n in m.notes)


def test_coff_with_vertex_and_face_colours(tmp_path):
    pts = "".join(line + " 0.5 0.5 0.5 1\n" for line in CUBE_PTS.splitlines())
    faces = "".join(line + " 255 0 0\n" for line in CUBE_QUADS.splitlines())
    m = read_mesh(write(tmp_path, "c.off", f"COFF\n8 6 0\n{pts}{faces}"))
    assert m.area == pytest.approx(24.0)


def test_nonconvex_polygon_is_ear_clipped(tmp_path):
    # an L-shaped hexagon of area 3
    text = "OFF\n6 1 0\n0 0 0\n2 0 0\n2 1 0\n1 1 0\n1 2 0\n0 2 0\n6 0 1 2 3 4 5\n"
    m = read_mesh(write(tmp_path, "L.off", text))
    assert m.n_cells == 4
    assert m.area == pytest.approx(3.0)
    assert any("ear clipping" in n for n in m.notes)


def test_line_and_token_off_paths_read_the_same_arrays_and_the_line_path_declines_other_layouts():
    """The loadtxt path (one vertex or triangle per line) gives exactly the token path's arrays, and leaves
    every layout it cannot prove (several vertices on a line, a quad, trailing data, colours) to the others."""
    from shapedna.geometry.off_format import read_line_triangle_off, read_plain_triangle_off

    m = icosphere(resolution=2)
    rng = np.random.default_rng(0)
    pts = m.points * (1 + 1e-3 * rng.standard_normal((m.n_points, 1)))
    body = "".join(f"{float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in pts) + "".join(
        f"3 {a} {b} {c}\n" for a, b, c in m.cells
    )
    for head in (f"OFF\n{m.n_points} {m.n_cells} 0\n", f"OFF {m.n_points} {m.n_cells} 0\r\n"):
        lines, tokens = read_line_triangle_off(head + body), read_plain_triangle_off(head + body)
        assert lines is not None
        np.testing.assert_array_equal(lines[0], pts)  # repr round-trips: bit for bit
        np.testing.assert_array_equal(lines[0], tokens[0])
        np.testing.assert_array_equal(lines[1][0], tokens[1][0])
    tri = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n"
    for text in (
        "OFF\n3 1 0\n0 0 0 1 0 0\n0 1 0\n3 0 1 2\n",  # two vertices on a line
        tri + "4 0 1 2 1\n",
        tri + "3 0 1 2\n3 0 1 2\n",  # more faces than counted
        tri + "3 0 1 2 255 0 0\n",  # a face colour
        "COFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    ):
        assert read_line_triangle_off(text) is None
    assert read_line_triangle_off(tri + "3 0 1 2\n\n") is not None
    assert read_line_triangle_off(tri + "3 0 1 2\n \t\n") is not None  # whitespace after the data: still this layout


@pytest.mark.filterwarnings("error")  # numpy's loadtxt warns on a blank line inside the rows it reads
@pytest.mark.parametrize("blank", ["\n", "   \n", "\t\r\n"])
def test_an_off_file_with_a_blank_line_inside_reads_without_a_warning(tmp_path, blank):
    from shapedna.geometry.off_format import read_off

    rows = ["0 0 0\n", "1 0 0\n", "0 1 0\n", "0 0 1\n", "3 0 1 2\n", "3 0 1 3\n", "3 0 2 3\n", "3 1 2 3\n"]
    plain = tmp_path / "plain.off"
    plain.write_text("OFF\n4 4 0\n" + "".join(rows))
    gapped = tmp_path / "gapped.off"
    gapped.write_text("OFF\n4 4 0\n" + "".join(rows[:4]) + blank + "".join(rows[4:]))
    (p0, f0), (p1, f1) = read_off(plain), read_off(gapped)
    np.testing.assert_array_equal(p0, p1)
    np.testing.assert_array_equal(f0[0], f1[0])


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("", "empty"),
        ("PLY\n3 1 0\n", "OFF header"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n", "truncated"),
        ("OFF\nthree 1 0\n", "counts"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 x\n", "not a vertex index"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "fewer than 3 vertices"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "fewer than 3 vertices"),
        ("4OFF\n3 1 0\n", "not supported"),
    ],
)
def test_broken_off_files_raise_clear_errors(tmp_path, text, words):
    with pytest.raises(MeshFormatError, match=words):
        read_mesh(write(tmp_path, "bad.off", text))


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_mesh(tmp_path / "nope.off")


@pytest.mark.parametrize("ext", [".obj", ".ply", ".stl", ".vtk", ".vtu", ".off"])
def test_formats_round_trip_to_the_same_spectrum(tmp_path, ext):
    meshio = pytest.importorskip("meshio")
    mesh = icosphere(resolution=2)
    path = tmp_path / f"s{ext}"
    if ext == ".off":
        lines = [f"OFF\n{mesh.n_points} {mesh.n_cells} 0"]
        lines += [" ".join(repr(float(c)) for c in p) for p in mesh.points]
        lines += ["3 " + " ".join(map(str, c)) for c in mesh.cells]
        path.write_text("\n".join(lines) + "\n")
    else:
        meshio.write(
            path, meshio.Mesh(mesh.points, [("triangle", mesh.cells)]), **({"binary": False} if ext == ".stl" else {})
        )
    ref = compute_spectrum(mesh, k=12).eigenvalues
    got = compute_spectrum(path, k=12).eigenvalues
    # STL stores float32 coordinates
    rtol = 1e-6 if ext == ".stl" else 1e-10
    np.testing.assert_allclose(got, ref, rtol=rtol, atol=rtol * ref[-1])


@pytest.mark.parametrize("ext", [".vtu", ".msh", ".mesh"])
def test_volume_meshes_read_as_tet_meshes_with_the_box_spectrum(tmp_path, ext):
    meshio = pytest.importorskip("meshio")
    from shapedna.geometry.known_spectra import box_eigenvalues
    from shapedna.geometry.mesh.tet import TetMesh
    from shapedna.geometry.meshing.polyhedra import box_tet_mesh

    box = box_tet_mesh(n=6)
    path = tmp_path / f"cube{ext}"
    meshio.write(path, meshio.Mesh(box.points, [("tetra", box.cells)]))
    mesh = read_mesh(path)
    assert isinstance(mesh, TetMesh) and mesh.volume == pytest.approx(1.0)
    spec = compute_spectrum(path, k=4, degree=2, bc="dirichlet")
    assert spec.dim == 3 and spec.measure == pytest.approx(1.0)
    # the file holds the same mesh: the same spectrum to round-off, near the cube's (P2 at h = 1/6)
    ref = compute_spectrum(box, k=4, degree=2, bc="dirichlet").eigenvalues
    np.testing.assert_allclose(spec.eigenvalues, ref, rtol=1e-10)
    assert np.all(spec.eigenvalues >= box_eigenvalues(1, 1, 1, 4))
