"""Real users' files, generated here: read correctly (welded, split well) or refused with the file and the remedy."""

import numpy as np
import pytest

from shapedna import compute_spectrum, load_shape
from shapedna.cli.main import main
from shapedna.errors import (
    DegenerateMeshError,
    DuplicateCellError,
    MeshError,
    MeshFormatError,
    NonManifoldError,
    ShapeFileNotFoundError,
    UnsupportedFormatError,
)

SQUARE = "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n"


def off_text(points: np.ndarray, cells: np.ndarray) -> str:
    lines = [f"OFF\n{len(points)} {len(cells)} 0"]
    lines += [" ".join(repr(float(c)) for c in p) for p in points]
    lines += [f"{len(c)} " + " ".join(map(str, c)) for c in cells]
    return "\n".join(lines) + "\n"


def two_patch_square(n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """The unit square as two n/2 × n patches [0, ½] × [0, 1] and [½, 1] × [0, 1], each with its own seam vertices."""
    points, cells = [], []
    for x0 in (0.0, 0.5):
        x, y = np.meshgrid(np.linspace(x0, x0 + 0.5, n // 2 + 1), np.linspace(0, 1, n + 1), indexing="ij")
        base = sum(len(p) for p in points)
        points.append(np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)]))
        i, j = np.meshgrid(np.arange(n // 2), np.arange(n), indexing="ij")
        v = (base + i * (n + 1) + j).ravel()
        cells += [np.column_stack([v, v + n + 1, v + n + 2]), np.column_stack([v, v + n + 2, v + 1])]
    return np.vstack(points), np.vstack(cells)


def test_duplicated_seam_is_welded_to_the_square(tmp_path):
    path = tmp_path / "two-patches.off"
    path.write_text(off_text(*two_patch_square()))
    s = compute_spectrum(path, k=6, degree=3)
    # the unit square's Neumann eigenvalues π²(m² + n²): 0, π², π², 2π², 4π², 4π²
    exact = np.pi**2 * np.array([0, 1, 1, 2, 4, 4])
    np.testing.assert_allclose(s.eigenvalues, exact, rtol=1e-3, atol=1e-8)
    assert s.n_components == 1 and s.n_zero_modes == 1
    assert any(n.startswith("welded 7 coincident vertices") for n in s.notes)
    assert s.recipe == "read-v4;weld=manifold"


def test_no_weld_keeps_the_cut_two_rectangles(tmp_path, capsys):
    path = tmp_path / "two-patches.off"
    path.write_text(off_text(*two_patch_square()))
    s = compute_spectrum(path, k=4, degree=3, weld=False)
    # two ½ × 1 rectangles: each has 0 and π², 4π², ...
    np.testing.assert_allclose(s.eigenvalues, np.pi**2 * np.array([0, 0, 1, 1]), rtol=1e-3, atol=1e-8)
    assert s.n_components == 2 and s.recipe == "read-v4;no-weld"
    assert not any("welded" in n for n in s.notes)
    out = tmp_path / "s.json"
    assert main(["spectrum", str(path), "-k", "3", "--no-weld", "-o", str(out)]) == 0
    assert '"recipe": "read-v4;no-weld"' in out.read_text()


def test_weld_that_collapses_a_triangle_is_degenerate_and_drop_degenerate_repairs_it(tmp_path):
    # vertex 4 is a copy of vertex 2, so triangle (1, 2, 4) collapses when welded: not welded, it has zero area
    text = "OFF\n5 3 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n1 1 0\n3 0 1 2\n3 0 2 3\n3 1 2 4\n"
    path = tmp_path / "collapse.off"
    path.write_text(text)
    with pytest.raises(DegenerateMeshError, match="zero area"):
        load_shape(path)
    with pytest.raises(DegenerateMeshError, match="1 repeats a vertex") as info:
        load_shape(path, weld="all")
    assert str(path) in str(info.value) and "--repair drop-degenerate" in str(info.value)
    assert "repair='drop-degenerate'" in str(info.value)
    for weld in (True, "all"):
        mesh = load_shape(path, repair="drop-degenerate", weld=weld)
        assert mesh.n_cells == 2 and mesh.area == pytest.approx(1.0)


def test_weld_that_would_make_an_edge_nonmanifold_is_not_made(tmp_path):
    # a fin: the third triangle's vertices 4, 5 are copies of the square's diagonal 0–2
    text = SQUARE.replace("4 2 0", "7 3 0").replace("3 0 1 2", "0 0 0\n1 1 0\n0.5 0.5 1\n3 0 1 2") + "3 4 5 6\n"
    path = tmp_path / "fin.off"
    path.write_text(text)
    s = compute_spectrum(path, k=3)  # the fin stays a piece of its own: two components
    assert s.n_components == 2 and any("kept 2 coincident vertices apart" in n for n in s.notes)
    with pytest.raises(NonManifoldError, match="--weld all") as info:
        compute_spectrum(path, k=3, weld="all")
    assert str(path) in str(info.value)


def ply_with_edges() -> str:
    """CGAL's colored_tetra.ply in miniature: a valid PLY whose `edge` element makes meshio call sys.exit."""
    head = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
    head += "element face 4\nproperty list uchar int vertex_indices\n"
    head += "element edge 6\nproperty int vertex1\nproperty int vertex2\nend_header\n"
    body = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"
    return head + body + "0 1\n0 2\n0 3\n1 2\n1 3\n2 3\n"


CLOUD_PLY = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
CLOUD_PLY += "end_header\n0 0 0\n1 0 0\n0 1 0\n"


@pytest.mark.parametrize(
    ("name", "content", "error", "words"),
    [
        ("garbage.off", "hello world\n", MeshFormatError, "OFF header"),
        ("garbage.vtu", b"\x00\x01garbage" * 20, MeshFormatError, "convert it"),
        ("truncated.off", SQUARE[:-12], MeshFormatError, "truncated"),
        ("overflow.off", SQUARE.replace("3 0 2 3", "3 0 2 " + "1" + "0" * 30), MeshFormatError, "beyond"),
        ("negative.off", "OFF\n-4 2 0\n", MeshFormatError, "negative counts"),
        ("outside.off", SQUARE.replace("3 0 2 3", "3 0 2 7"), MeshError, "indices"),
        ("part.step", "ISO-10303-21;\n", MeshFormatError, "OpenCASCADE cannot read it|holds no faces"),
        ("scan.xyz", "0 0 0\n1 0 0\n", UnsupportedFormatError, "point cloud"),
        ("scan.ply", CLOUD_PLY, UnsupportedFormatError, "reconstruct a mesh"),
        ("scan.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", UnsupportedFormatError, "point cloud"),
        ("mesh.foo", "0 0 0\n", UnsupportedFormatError, "cannot read '.foo' files"),
        ("doubled.off", SQUARE.replace("4 2 0", "4 3 0") + "3 2 1 0\n", DuplicateCellError, "Remove Duplicate"),
        ("huge.off", SQUARE.replace("1 1 0", "1e120 1 0"), MeshError, "rescale"),
    ],
)
def test_bad_files_are_refused_with_the_file_and_the_remedy(tmp_path, name, content, error, words):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    with pytest.raises(error, match=words) as info:
        compute_spectrum(path, k=3)
    assert str(path) in str(info.value)


def test_truncated_binary_ply_is_a_format_error(tmp_path):
    meshio = pytest.importorskip("meshio")
    full = tmp_path / "full.ply"
    meshio.write(full, meshio.Mesh(np.eye(3), [("triangle", np.array([[0, 1, 2]] * 8))]))
    cut = tmp_path / "cut.ply"
    cut.write_bytes(full.read_bytes()[:-7])
    with pytest.raises(MeshFormatError, match="truncated") as info:
        load_shape(cut)
    assert str(cut) in str(info.value)


def test_folder_is_not_a_shape_file(tmp_path):
    with pytest.raises(ShapeFileNotFoundError, match="is a folder") as info:
        compute_spectrum(tmp_path, k=3)
    assert isinstance(info.value, FileNotFoundError) and str(tmp_path) in str(info.value)
    with pytest.raises(ShapeFileNotFoundError, match="not found"):
        load_shape(tmp_path / "nope.off")


def test_byte_order_mark_is_not_data(tmp_path):
    path = tmp_path / "bom.off"
    path.write_text("\ufeff" + SQUARE, encoding="utf-8")
    assert load_shape(path).area == pytest.approx(1.0)


def test_quads_are_split_along_a_good_diagonal(tmp_path):
    # corners 0, 1, 2 on a line (CGAL's mpi.off): the shorter diagonal 0–2 would give a zero-area triangle
    path = tmp_path / "quad.off"
    path.write_text("OFF\n4 1 0\n0 0 0\n1 0 0\n1.5 0 0\n0.5 2 0\n4 0 1 2 3\n")
    mesh = load_shape(path)
    assert mesh.area == pytest.approx(1.5) and len(mesh.degenerate_triangles()) == 0
    assert any("1 along the longer one" in n for n in mesh.notes)
    # a dart: the shorter diagonal 0–2 runs outside it and would fold the triangles over each other
    path.write_text("OFF\n4 1 0\n0 0 0\n4 1 0\n0 2 0\n0.5 1 0\n4 0 1 2 3\n")
    assert load_shape(path).area == pytest.approx(3.5)


def test_complex_coordinates_in_arrays_are_refused_not_truncated():
    with pytest.raises(MeshError, match="complex"):
        compute_spectrum((np.array([[0, 0, 0], [1, 0, 0], [0, 1j, 0]]), np.array([[0, 1, 2]])), k=2)


def test_stl_with_a_collapsed_facet_is_repaired_on_request(tmp_path):
    # as OCCT writes them: a facet whose corners coincide after the STL's copies are merged
    facets = [((0, 0, 0), (1, 0, 0), (1, 1, 0)), ((0, 0, 0), (1, 1, 0), (0, 1, 0)), ((0, 0, 0), (1, 1, 0), (1, 1, 0))]
    text = "solid s\n" + "".join(
        "facet normal 0 0 1\nouter loop\n" + "".join(f"vertex {x} {y} {z}\n" for x, y, z in f) + "endloop\nendfacet\n"
        for f in facets
    )
    path = tmp_path / "occt.stl"
    path.write_text(text + "endsolid s\n")
    with pytest.raises(DegenerateMeshError, match="--repair drop-degenerate"):
        load_shape(path)
    s = compute_spectrum(path, k=3, repair="drop-degenerate")
    assert s.measure == pytest.approx(1.0) and s.recipe == "read-v4;weld=manifold;repair=drop-degenerate"


def _binary_ply_with_edges(order: str) -> bytes:
    """The tetrahedron of ply_with_edges() as binary PLY (``<`` little, ``>`` big endian), edges included."""
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    head = ply_with_edges().split("end_header")[0].replace("format ascii", f"format {fmt}") + "end_header\n"
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=order + "f4")
    faces = np.zeros(4, dtype=[("n", "u1"), ("v", order + "i4", (3,))])
    faces["n"], faces["v"] = 3, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    edges = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]], dtype=order + "i4")
    return head.encode() + points.tobytes() + faces.tobytes() + edges.tobytes()


def test_a_valid_ply_with_an_edge_element_is_read_like_its_off_twin(tmp_path):
    """meshio stops at the edge element (CGAL's colored_tetra.ply): shapedna's own PLY reader reads it."""
    off = tmp_path / "tetra.off"
    off.write_text("OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")
    want = compute_spectrum(off, k=4, degree=2).eigenvalues
    ascii_ply = tmp_path / "edges.ply"
    ascii_ply.write_text(ply_with_edges())
    np.testing.assert_array_equal(compute_spectrum(ascii_ply, k=4, degree=2).eigenvalues, want)
    for order in "<>":
        path = tmp_path / f"edges{'le' if order == '<' else 'be'}.ply"
        path.write_bytes(_binary_ply_with_edges(order))
        np.testing.assert_array_equal(compute_spectrum(path, k=4, degree=2).eigenvalues, want)
    truncated = tmp_path / "cut.ply"
    truncated.write_bytes(_binary_ply_with_edges("<")[:-60])  # into the faces: meshio's error stands
    with pytest.raises(MeshFormatError, match="cannot read"):
        load_shape(truncated)


def test_invariants_read_the_mesh_with_the_weld_asked_for(tmp_path):
    """`shapedna invariants` dropped --no-weld: the two unwelded rectangles were read as one square."""
    import json

    path = tmp_path / "two-patches.off"
    path.write_text(off_text(*two_patch_square()))
    out = tmp_path / "inv.json"
    corners = {}
    for extra in ([], ["--no-weld"]):
        assert main(["invariants", str(path), "-k", "60", *extra, "-o", str(out)]) == 0
        corners[bool(extra)] = json.loads(out.read_text())["mesh_constant_term"]
    # the constant term of the shape read: four right corners of the square, π²(1 − 1/4)/(12π²) = 1/4,
    # or eight of the two ½ × 1 rectangles, 1/2
    assert corners == pytest.approx({False: 0.25, True: 0.5}, rel=1e-12)
