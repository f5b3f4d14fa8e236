"""The SQLite store: exact round trip, de-duplication, concurrent writers, retrieval."""

import multiprocessing as mp

import numpy as np
import pytest

from shapedna import compute_spectrum, load_shape
from shapedna.store import Store
from tests.helpers import drawn_colours


@pytest.fixture(scope="module")
def spectra():
    specs = {
        "sphere": compute_spectrum("sphere", k=20, degree=2, resolution=3),
        "ellipsoid": compute_spectrum("ellipsoid:a=1,b=1,c=1.5", k=20, degree=2, resolution=3),
        "torus": compute_spectrum("torus", k=20, degree=2, resolution=6),
        "big sphere": compute_spectrum("sphere:radius=4", k=20, degree=2, resolution=3),
    }
    return specs


def test_round_trip_is_bit_identical_and_deduplicated(tmp_path, spectra):
    path = tmp_path / "db.sqlite"
    with Store(path) as db:
        ids = {name: db.add(s, name=name, tags=("test",)) for name, s in spectra.items()}
        assert db.add(spectra["torus"], name="again") == ids["torus"]  # same computation: no new row
        assert len(db) == 4
    with Store(path) as db:  # reopened from the file
        got = db.get(ids["torus"])
        assert np.array_equal(got.spectrum.eigenvalues, spectra["torus"].eigenvalues)
        assert got.spectrum.eigenvalues.dtype == np.float64 and got.tags == ("test",)
        assert got.spectrum.source_hash == spectra["torus"].source_hash
        assert db.remove(ids["torus"]) and len(db) == 3
        with pytest.raises(KeyError):
            db.get(ids["torus"])


def test_query_ranks_copies_first_whatever_their_size(tmp_path, spectra):
    with Store(tmp_path / "db.sqlite") as db:
        for name in ("ellipsoid", "torus", "big sphere"):
            db.add(spectra[name], name=name)
        hits = db.query(spectra["sphere"], top=3)
        assert hits[0][1].name == "big sphere"  # the same shape, 4× larger
        assert hits[0][0] < 1e-8 < hits[1][0]


def _writer(args):
    path, r = args
    spec = compute_spectrum(f"sphere:radius={r}", k=8, degree=1, resolution=2)
    with Store(path) as db:
        return db.add(spec, name=f"r={r}")


def test_concurrent_writers(tmp_path):
    path = str(tmp_path / "db.sqlite")
    Store(path).close()
    radii = [1.0 + 0.1 * i for i in range(8)]
    with mp.get_context("spawn").Pool(4) as pool:
        ids = pool.map(_writer, [(path, r) for r in radii] * 2)  # every shape twice, racing
    with Store(path) as db:
        assert len(db) == 8 and len(set(ids)) == 8
        assert sorted(s.name for s in db.all()) == sorted(f"r={r}" for r in radii)


def test_cli_db_add_list_query(tmp_path, capsys):
    import json

    from shapedna.cli.main import main

    db = str(tmp_path / "shapes.sqlite")
    shapes = ["sphere:radius=2", "torus", "ellipsoid:a=1,b=1,c=1.5", "no-such-shape"]
    assert main(["db", "add", *shapes, "--db", db, "-p", "2", "-k", "15", "--resolution", "3"]) == 1  # one failure
    out = capsys.readouterr().out
    assert "3 stored, 1 failed" in out
    with Store(db) as store:
        assert len(store) == 3 and store.failures()[0][0] == "no-such-shape"
    assert main(["db", "list", "--db", db]) == 0
    assert "torus" in capsys.readouterr().out
    assert main(["db", "query", "sphere", "--db", db, "-p", "2", "-k", "15", "--resolution", "3", "--json"]) == 0
    hits = json.loads(capsys.readouterr().out)
    assert hits[0]["name"] == "sphere:radius=2" and hits[0]["distance"] < 1e-8
    png = tmp_path / "map.png"
    assert main(["db", "mds", "--db", db, "-o", str(png)]) == 0
    assert "3 stored shapes, n = 14" in capsys.readouterr().out
    assert sum(v for c, v in drawn_colours(png).items() if c != "grey") > 50  # the map's markers are drawn
    assert main(["db", "mds", "--db", db, "-o", str(png), "--bc", "dirichlet"]) == 1  # none of that kind


def test_cli_db_folder_jobs_resume_show_remove_export(tmp_path, capsys, shared_meshes):
    import json

    from shapedna.cli.main import main

    folder = tmp_path / "meshes"
    folder.mkdir()
    for name in ("cow.off", "hand.off", "degtri_sliding.off"):
        (folder / name).write_bytes((shared_meshes / name).read_bytes())
    db = str(tmp_path / "s.sqlite")
    args = ["db", "add", str(folder), "--db", db, "-k", "10"]
    assert main([*args, "--jobs", "2"]) == 1  # the degenerate mesh fails, the others are stored
    assert "2 stored, 1 failed" in capsys.readouterr().out
    assert main(args) == 1  # resume: the two stored ones are skipped, only the broken one is retried
    assert "0 stored, 1 failed, 2 already there" in capsys.readouterr().out
    assert main(["db", "show", "1", "--db", db]) == 0
    assert "eigenvalues:" in capsys.readouterr().out
    out = tmp_path / "all.json"
    assert main(["db", "export", str(out), "--db", db]) == 0
    rows = json.loads(out.read_text())
    assert len(rows) == 2 and all(len(r["eigenvalues"]) == 10 for r in rows)
    assert main(["db", "export", str(tmp_path / "all.csv"), "--db", db]) == 0
    assert main(["db", "remove", "1", "--db", db]) == 0
    with Store(db) as store:
        assert len(store) == 1


def test_vectorized_fingerprints_and_ranking_equal_brute_force(tmp_path):
    from shapedna.fingerprint import NORMALIZATIONS, distance_matrix, fingerprint

    specs = [
        compute_spectrum("sphere:radius=2", k=14, degree=1, resolution=3),
        compute_spectrum("disk", k=12, degree=2, bc="dirichlet", resolution=4),  # no zero mode
        compute_spectrum("torus", k=16, degree=1, resolution=6),
        compute_spectrum("rectangle:a=1,b=2", k=12, degree=2, resolution=4),
        compute_spectrum("cylinder", k=20, degree=1, resolution=8),
    ]
    with Store(tmp_path / "db.sqlite") as db:
        ids = db.add_many(specs)
        for norm in (x for x in NORMALIZATIONS if x != "spectral-area"):
            got_ids, mat = db.fingerprint_matrix(10, normalization=norm, reweight=norm == "slope")
            assert got_ids.tolist() == ids
            want = np.array([fingerprint(s, normalization=norm, n=10, reweight=norm == "slope").values for s in specs])
            assert np.allclose(mat, want, rtol=1e-14, atol=0)  # the same arithmetic, up to BLAS summation order
        query = compute_spectrum("ellipsoid:a=1,b=1,c=1.3", k=14, degree=1, resolution=3)
        hits = db.query(query, top=5, normalization="first", n=10, method="wesd")
        same = [i for i, s in enumerate(specs) if s.boundary == "neumann"]  # the Dirichlet disk is another problem
        q = fingerprint(query, normalization="first", n=10).values
        rows = np.array([fingerprint(specs[i], normalization="first", n=10).values for i in same])
        brute = distance_matrix(q[None], rows, method="wesd")[0]
        assert [h.id for _, h in hits] == [ids[same[i]] for i in np.argsort(brute, kind="stable")]
        assert np.allclose([d for d, _ in hits], np.sort(brute), rtol=1e-12, atol=0)


#: The spectra table of store schema 1 (schema 2 added ``errors``, 3 the write counter in ``meta``, 4 ``recipe``).
SPECTRA_V1 = """
CREATE TABLE spectra (
    id INTEGER PRIMARY KEY, name TEXT NOT NULL, source TEXT NOT NULL, content_hash TEXT NOT NULL,
    degree INTEGER NOT NULL, boundary TEXT NOT NULL, k INTEGER NOT NULL, dim INTEGER NOT NULL,
    n_dofs INTEGER NOT NULL, measure REAL NOT NULL, n_components INTEGER NOT NULL, has_boundary INTEGER NOT NULL,
    eigenvalues BLOB NOT NULL, solver TEXT NOT NULL, timings TEXT NOT NULL, notes TEXT NOT NULL, tags TEXT NOT NULL,
    version TEXT NOT NULL, created REAL NOT NULL{errors},
    UNIQUE (content_hash, degree, boundary, k)
);
"""


def _old_store(path, version):
    """A store of schema ``version`` (1–3) with one row, built with plain SQL."""
    import json
    import sqlite3

    con = sqlite3.connect(path)
    con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    con.execute(SPECTRA_V1.format(errors=",\n    errors BLOB" if version >= 2 else ""))
    con.execute(
        "CREATE TABLE failures (id INTEGER PRIMARY KEY, source TEXT NOT NULL, error TEXT NOT NULL,"
        " created REAL NOT NULL)"
    )
    con.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(version),))
    old = np.array([0.0, 2.0, 2.0, 2.0, 6.0])
    con.execute(
        "INSERT INTO spectra (name, source, content_hash, degree, boundary, k, dim, n_dofs, measure, n_components,"
        " has_boundary, eigenvalues, solver, timings, notes, tags, version, created)"
        " VALUES ('old', 'old', 'h-old', 1, 'neumann', 5, 2, 100, 12.5, 1, 0, ?, 'null', '{}', '[]', ?, '0.0', 0.0)",
        (old.astype("<f8").tobytes(), json.dumps(["kept"])),
    )
    if version == 3:
        con.execute("INSERT INTO meta VALUES ('generation', '1')")
    con.commit()
    con.close()
    return old


@pytest.mark.parametrize("version", [1, 2, 3])
def test_an_old_store_is_migrated(tmp_path, version):
    import sqlite3

    path = tmp_path / f"v{version}.sqlite"
    old = _old_store(path, version)
    spec = compute_spectrum("torus", k=6, degree=1, resolution=6, estimate_errors=True)
    with Store(path) as db:
        (row,) = db.all()  # the old row reads back as it was, with no recipe
        assert row.name == "old" and row.tags == ("kept",) and np.array_equal(row.spectrum.eigenvalues, old)
        assert row.spectrum.errors is None and row.spectrum.recipe == "" and row.spectrum.polyhedral is None
        sid = db.add(spec)
        assert np.array_equal(db.get(sid).spectrum.errors, spec.errors)
        assert (db.get(sid).spectrum.polyhedral, db.get(sid).spectrum.corner_term) == (False, False)  # the facts
        assert db.fingerprint_matrix(4)[0].tolist() == [row.id, sid]  # the query cache counts writes from here on
    with sqlite3.connect(path) as con:
        assert con.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0] == "6"


def test_an_add_killed_midway_is_completed_by_the_next_run(tmp_path):
    import subprocess
    import sys
    import time

    db = tmp_path / "k.sqlite"
    shapes = [f"sphere:radius={1 + i / 10}" for i in range(12)]
    argv = [
        sys.executable,
        "-m",
        "shapedna",
        "db",
        "add",
        *shapes,
        "--db",
        str(db),
        "-p",
        "3",
        "-k",
        "30",
        "--resolution",
        "5",
    ]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None:
            if db.exists():
                with Store(db) as store:
                    if len(store) >= 2:
                        break
            time.sleep(0.05)
        proc.kill()  # SIGKILL: no clean-up of any kind
    finally:
        proc.wait()
    with Store(db) as store:
        done = len(store)
        assert 2 <= done and all(len(r.spectrum) == 30 for r in store.all())  # only whole rows
    if done == len(shapes):
        pytest.skip("the add finished before it could be killed")
    out = subprocess.run(argv, capture_output=True, text=True, check=True).stdout
    assert f"{len(shapes) - done} stored, 0 failed, {done} already there" in out
    with Store(db) as store:
        assert sorted(r.name for r in store.all()) == sorted(shapes)


def test_query_ranks_only_spectra_of_the_same_problem(tmp_path):
    from shapedna.store import identify

    with Store(tmp_path / "db.sqlite") as db:
        db.add(compute_spectrum("disk", k=10, degree=1, bc="dirichlet", resolution=4), name="dirichlet disk")
        db.add(compute_spectrum("disk", k=10, degree=1, bc="neumann", resolution=4), name="neumann disk")
        db.add(compute_spectrum("sphere", k=10, degree=1, resolution=2), name="sphere")  # closed: Neumann kind
        neumann = compute_spectrum("square", k=10, degree=1, resolution=4)
        assert {h.name for _, h in db.query(neumann, top=10)} == {"neumann disk", "sphere"}
        dirichlet = compute_spectrum("square", k=10, degree=1, bc="dirichlet", resolution=8, estimate_errors=True)
        assert [h.name for _, h in db.query(dirichlet, top=10)] == ["dirichlet disk"]
        solid = compute_spectrum("cube:resolution=2", k=6, degree=1, estimate_errors=True)
        assert db.query(solid) == []
        with pytest.raises(ValueError, match="no 3-D spectrum"):
            identify(solid, db)


def test_query_cache_follows_every_write(tmp_path):
    """Queries keep the per-k matrices in memory; adding or removing a spectrum (any connection) makes them stale."""
    specs = [compute_spectrum(f"sphere:radius={r}", k=8, degree=1, resolution=2) for r in (1.0, 2.0)]
    other = compute_spectrum("torus", k=8, degree=1, resolution=6)
    path = tmp_path / "db.sqlite"
    with Store(path) as db:
        first, second = db.add_many(specs)
        assert db.fingerprint_matrix(5)[0].tolist() == [first, second]
        third = db.add(other)
        assert db.fingerprint_matrix(5)[0].tolist() == [first, second, third]
        assert db.remove(first)
        with Store(path) as again:  # another connection sees the change too
            assert again.fingerprint_matrix(5)[0].tolist() == [second, third]
        readded = db.add(specs[0])  # may reuse the largest id: the counter, not the ids, says what is stale
        ids, mat = db.fingerprint_matrix(5, normalization="first")
        assert sorted(ids.tolist()) == sorted([second, third, readded])
        assert np.allclose(mat[ids.tolist().index(readded)], mat[ids.tolist().index(second)], rtol=1e-10)  # same shape


def test_the_shapes_facts_are_stored_and_copied(tmp_path):
    """A mesh's spectrum is polyhedral, a polygon's has a corner term: both survive the store and db copy."""
    from shapedna.fingerprint.budget import polyhedral_note
    from shapedna.store import copy_store

    ico = load_shape("icosphere:resolution=2")
    arrays = compute_spectrum((np.asarray(ico.points), np.asarray(ico.cells)), k=5, degree=2)
    square = compute_spectrum("square", k=5, degree=2, resolution=4)
    with Store(tmp_path / "a.sqlite") as a, Store(tmp_path / "b.sqlite") as b:
        ids = [a.add(arrays), a.add(square)]
        copy_store(a, b)
        for store in (a, b):
            got = [(r.spectrum.polyhedral, r.spectrum.corner_term) for r in store.all()]
            assert got == [(True, False), (False, False)]
        stored = a.get(ids[0]).spectrum
        assert stored.source == "(vertices, faces) arrays" and polyhedral_note(stored, "x")  # told by the fact


def test_an_id_that_is_not_an_integer_is_a_type_error_naming_it(tmp_path):
    # SQLite would bind "1" and 1.5, and fail on a list with a binding error that names no id
    store = Store(tmp_path / "s.sqlite")
    sid = store.add(compute_spectrum("sphere", k=4, resolution=2))
    for bad in ([sid], "1", 1.0, True, None):
        with pytest.raises(TypeError, match="id is an integer"):
            store.remove(bad)
        with pytest.raises(TypeError, match="id is an integer"):
            store.get(bad)
    with pytest.raises(TypeError, match="call it once per id"):
        store.remove([sid])
    assert store.get(np.int64(sid)).id == sid and store.remove(np.int64(sid)) and not store.remove(sid)
