"""The service's identify is the CLI's: a mesh suspect the spectra leave undetermined is proven by its mesh map."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from shapedna import compute_spectrum
from shapedna.geometry import TriangleMesh, load_shape
from shapedna.geometry.mesh_files import write_off
from shapedna.geometry.meshing.polyhedra import torus_mesh
from shapedna.store import Store
from shapedna.web.service import Service


def test_the_service_identifies_a_renumbered_subdivided_copy_by_its_mesh_map(tmp_path):
    t = torus_mesh(resolution=10)
    p = np.asarray(t.points)
    original = write_off(TriangleMesh(p * (1 + 0.1 * np.sin(3 * p[:, :1])), t.cells), tmp_path / "bumpy.off")
    sub = load_shape(original).subdivided(1)
    perm = np.random.default_rng(2).permutation(sub.n_points)
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(len(perm))
    copy = TriangleMesh((2.0 * np.asarray(sub.points))[perm], inverse[np.asarray(sub.cells)])
    arrays = (np.asarray(copy.points), np.asarray(copy.cells))  # what the worker sends back
    suspect = compute_spectrum(copy, k=12, estimate_errors=True)
    with Store(tmp_path / "s.sqlite") as db:
        db.add(compute_spectrum(str(original), k=12, estimate_errors=True), name="bumpy")
        db.add(compute_spectrum("torus-mesh", k=12, estimate_errors=True), name="torus")
        service = SimpleNamespace(on_store=lambda fn: fn(db))  # the dispatcher's store, in-process
        plain = Service._identify(service, suspect)
        mapped = Service._identify(service, suspect, arrays)
    assert plain["verdict"] == "undetermined"
    assert mapped["verdict"] == "copy" and mapped["match"]["name"] == "bumpy"
    assert mapped["match"]["mesh_map"] and any(n.startswith("mesh map: #1") for n in mapped["notes"])
