"""Every real mesh in ../shared/data/meshes gives a spectrum or a one-line error."""

import numpy as np
import pytest

from shapedna import MeshError, compute_spectrum, read_mesh

# what is known about the files (CGAL sample data)
EXPECT = {
    "knot1.off": {"chi": 0, "closed": True},
    "3torus.off": {"chi": -4, "closed": True},
    "double-torus-example.off": {"chi": -2, "closed": True},
    "sphere966.off": {"chi": 2, "closed": True},
    "cube-meshed.off": {"chi": 2, "closed": True},
    "blobby_3cc.off": {"components": 3},
    "cylinder.off": {"closed": False},
    "elephant-with-holes.off": {"closed": False},
    "cube-shuffled.off": {"chi": 2, "consistent": False},
}
BROKEN = {"degtri_sliding.off": "zero area"}


def _files(folder):
    return sorted(p for p in folder.iterdir() if p.suffix == ".off")


def test_walk_all_shared_meshes(shared_meshes):
    files = _files(shared_meshes)
    assert len(files) >= 15
    for path in files:
        name = path.name
        if name in BROKEN:
            with pytest.raises(MeshError) as info:
                compute_spectrum(path, k=5)
            msg = str(info.value)
            assert BROKEN[name] in msg and "\n" not in msg
            continue
        mesh = read_mesh(path)
        k = min(20, len(mesh.used_vertices) - 1)
        spec = compute_spectrum(mesh, k=k)
        lam = spec.eigenvalues
        assert np.all(np.isfinite(lam)) and np.all(np.diff(lam) >= -1e-12 * lam[-1])
        # Neumann/closed: one zero eigenvalue per component, and the next is clearly positive
        nc = mesh.n_components
        assert np.all(np.abs(lam[:nc]) < 1e-8 * lam[-1]), name
        assert lam[nc] > 1e-6 * lam[-1], name
        exp = EXPECT.get(name, {})
        if "chi" in exp:
            assert mesh.euler_characteristic == exp["chi"], name
        if "closed" in exp:
            assert mesh.is_closed == exp["closed"], name
        if "components" in exp:
            assert nc == exp["components"]
        if "consistent" in exp:
            assert mesh.is_consistently_oriented == exp["consistent"]
            assert mesh.is_orientable


def test_degenerate_mesh_repairs_on_request(shared_meshes):
    spec = compute_spectrum(shared_meshes / "degtri_sliding.off", k=5, repair="drop-degenerate")
    assert any("removed 4 zero-area triangles" in n for n in spec.notes)
    assert spec.measure == pytest.approx(8.0)  # the two non-degenerate pairs: 4·2/2 + 4·2/2
