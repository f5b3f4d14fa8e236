"""Store files that are not what they should be, read-only stores, and the recipe of every row."""

import hashlib
import json
import os
import re
import sqlite3

import numpy as np
import pytest

from shapedna.errors import NotInStoreError, StoreError
from shapedna.solve import Spectrum
from shapedna.store import SCHEMA_VERSION, Store
from tests.store.test_store import _old_store


def _spectrum(i: int, *, k: int = 20, recipe: str = "", errors: bool = False) -> Spectrum:
    """A made-up spectrum (no computation): distinct hash, source and values per ``i``."""
    lam = np.r_[0.0, np.cumsum(1.0 + 0.5 * np.sin((i + 1) * np.arange(1, k)) ** 2)]
    return Spectrum(
        lam,
        2,
        100 + i,
        "neumann",
        4.0 + i,
        source=f"shape-{i}",
        source_hash=f"hash-{i}",
        recipe=recipe,
        errors=1e-4 * lam if errors else None,
    )


def _store(path, n: int = 6, **kw) -> None:
    with Store(path) as db:
        db.add_many([_spectrum(i, **kw) for i in range(n)])


def _fingerprint(path) -> tuple[str, int]:
    return hashlib.sha256(path.read_bytes()).hexdigest(), path.stat().st_mtime_ns


def _one_line_error(capsys, *words: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("shapedna: error:") and "\n" not in err and "Traceback" not in err, err
    for word in words:
        assert word in err, err
    return err


@pytest.fixture
def bad_stores(tmp_path):
    """Garbage, a truncated real store, someone else's SQLite database, and a store of a newer schema."""
    good = tmp_path / "good.sqlite"
    _store(good, n=150)  # several pages, so that the truncation cuts rows
    data = good.read_bytes()
    files = {
        "garbage": os.urandom(3000),
        "truncated": data[: len(data) // 2],
        "header-only": data[:100],
    }
    for name, content in files.items():
        (tmp_path / f"{name}.sqlite").write_bytes(content)
    foreign = tmp_path / "foreign.sqlite"
    with sqlite3.connect(foreign) as con:
        con.execute("CREATE TABLE people (name TEXT)")
    newer = tmp_path / "newer.sqlite"
    _store(newer, n=1)
    with sqlite3.connect(newer) as con:
        con.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    return {p.stem: p for p in tmp_path.glob("*.sqlite") if p.stem != "good"}


def test_damaged_foreign_and_newer_store_files_are_refused_in_one_line(bad_stores, tmp_path, capsys):
    from shapedna.cli.main import main

    spec = tmp_path / "s.json"
    spec.write_text(json.dumps(_spectrum(3, errors=True).to_dict()))
    words = {"garbage": "not a shapedna store", "foreign": "not a shapedna store", "newer": "schema 99"}
    for name, path in bad_stores.items():
        before = path.read_bytes()
        for readonly in (False, True):
            with pytest.raises(StoreError, match=re.escape(str(path))):
                with Store(path, readonly=readonly) as db:
                    db.all()
        for argv in (["db", "list"], ["db", "query", str(spec)], ["db", "add", str(spec)], ["identify", str(spec)]):
            assert main([*argv, "--db", str(path)]) == 1
            _one_line_error(capsys, str(path), words.get(name, ""))
        assert path.read_bytes() == before  # nothing created in someone else's file, nothing "repaired"


def test_a_read_only_store_is_read_without_writing(tmp_path, capsys):
    from shapedna.cli.main import main

    path = tmp_path / "ro.sqlite"
    _store(path, errors=True)
    path.chmod(0o444)  # tests run as root, where this stops nothing: SQLite's mode=ro must
    before = _fingerprint(path)
    spec = tmp_path / "q.json"
    spec.write_text(json.dumps(_spectrum(2, errors=True).to_dict()))
    db = ["--db", str(path)]
    assert main(["db", "list", *db]) == 0 and "shape-5" in capsys.readouterr().out
    assert main(["db", "show", "3", *db]) == 0 and "shape-2" in capsys.readouterr().out
    assert main(["db", "query", str(spec), *db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)[0]["name"] == "shape-2"
    assert main(["identify", str(spec), *db]) == 0 and "copy of #3 shape-2" in capsys.readouterr().out
    assert main(["db", "export", str(tmp_path / "all.csv"), *db]) == 0
    assert main(["db", "mds", *db, "--matrix", str(tmp_path / "d.npy"), "-o", str(tmp_path / "m.png")]) == 0
    assert _fingerprint(path) == before  # the bytes and the mtime of the store file
    with Store(path, readonly=True) as store, pytest.raises(StoreError, match="read-only"):
        store.add(_spectrum(9))
    assert _fingerprint(path) == before


def test_an_old_store_opened_read_only_is_read_as_it_is(tmp_path):
    path = tmp_path / "v3.sqlite"
    old = _old_store(path, 3)
    before = _fingerprint(path)
    with Store(path, readonly=True) as db:  # no migration: the file stays a version-3 store
        (row,) = db.all()
        assert db.schema_version == 3 and np.array_equal(row.spectrum.eigenvalues, old) and row.spectrum.recipe == ""
        assert db.has_source("old", 1, "neumann", 5, recipe="") and db.fingerprint_matrix(3)[0].tolist() == [row.id]
    assert _fingerprint(path) == before
    with Store(path) as db:
        assert db.schema_version == SCHEMA_VERSION == 6


def test_a_damaged_row_names_itself_and_the_store(tmp_path, capsys):
    from shapedna.cli.main import main

    path = tmp_path / "blob.sqlite"
    _store(path)
    with sqlite3.connect(path) as con:
        con.execute("UPDATE spectra SET eigenvalues = x'0102' WHERE id = 4")
    with Store(path) as db:
        assert len(db.get(3).spectrum) == 20  # the other rows read
        with pytest.raises(StoreError, match=r"row #4 is damaged .* 2 bytes, not 160 for k = 20"):
            db.get(4)
        with pytest.raises(StoreError, match="row #4"):
            db.fingerprint_matrix(5)  # the query cache reads every blob
    for argv in (["db", "list"], ["db", "mds", "-o", str(tmp_path / "m.png")], ["db", "show", "4"]):
        assert main([*argv, "--db", str(path)]) == 1
        _one_line_error(capsys, "row #4", str(path), "db remove 4")


def test_absent_ids_are_one_line_errors(tmp_path, capsys):
    from shapedna.cli.main import main

    path = tmp_path / "s.sqlite"
    _store(path, n=2)
    assert main(["db", "show", "99", "--db", str(path)]) == 1
    _one_line_error(capsys, "no stored shape with id 99", str(path))
    with Store(path) as db, pytest.raises(KeyError):  # NotInStoreError is a KeyError
        db.get(99)
    assert issubclass(NotInStoreError, KeyError)
    assert main(["db", "remove", "1", "99", "--db", str(path)]) == 1
    _one_line_error(capsys, "#99")
    assert main(["db", "list", "--db", str(tmp_path / "none.sqlite")]) == 1
    _one_line_error(capsys, "none.sqlite", "does not exist")
    assert not (tmp_path / "none.sqlite").exists()  # reading creates no store


def test_the_recipe_is_stored_required_by_resume_and_exported(tmp_path):
    path = tmp_path / "r.sqlite"
    with Store(path) as db:
        old = db.add(_spectrum(1), name="mesh.off", tags=("a",))  # computed before recipes were recorded
        assert db.has_source("mesh.off", 2, "neumann", 20, recipe="")
        assert not db.has_source("mesh.off", 2, "neumann", 20, recipe="read-v2;weld")
        # the same discrete geometry computed again by a recipe-recording reader: the same row, now with its recipe
        assert db.add(_spectrum(1, recipe="read-v2;weld"), name="mesh.off") == old
        assert db.get(old).spectrum.recipe == "read-v2;weld"
        assert db.has_source("mesh.off", 2, "neumann", 20, recipe="read-v2;weld")
        # other geometry (welded: a new hash) replaces the stale row in place: same id, its tags kept
        stale = db.add(_spectrum(2), name="other.off", tags=("b",))
        new = db.add(_spectrum(3, recipe="read-v2;weld"), name="other.off", tags=("c",), replaces=[stale])
        assert new == stale and len(db) == 2
        row = db.get(new)
        assert row.spectrum.source_hash == "hash-3" and row.tags == ("b", "c") and row.spectrum.recipe
        assert db.fingerprint_matrix(5)[0].tolist() == [old, new]  # the query cache saw the replacement
        assert db.stored_for("other.off", 2, "neumann", 20) == [(new, "hash-3", "read-v2;weld")]
        db.export(tmp_path / "all.json")
        db.export(tmp_path / "all.long.csv")
    assert [r["recipe"] for r in json.loads((tmp_path / "all.json").read_text())] == ["read-v2;weld"] * 2
    assert "read-v2;weld" in (tmp_path / "all.long.csv").read_text()


def test_a_foreign_spectra_table_of_the_right_schema_is_refused_naming_its_missing_columns(tmp_path, capsys):
    import sqlite3

    from shapedna.cli.main import main

    path = tmp_path / "foreign-table.sqlite"
    _store(path, n=2)
    with sqlite3.connect(path) as con:
        con.execute("ALTER TABLE spectra DROP COLUMN source")
    spec = tmp_path / "q.json"
    spec.write_text(json.dumps(_spectrum(1, errors=True).to_dict()))
    for argv in (["db", "list"], ["db", "query", str(spec)], ["db", "add", str(spec)], ["identify", str(spec)]):
        assert main([*argv, "--db", str(path)]) == 1
        _one_line_error(capsys, str(path), "no column source")


def test_db_export_writes_with_o_as_every_command_does(tmp_path, capsys):
    from shapedna.cli.main import main

    path = tmp_path / "s.sqlite"
    _store(path, n=2)
    assert main(["db", "export", "-o", str(tmp_path / "a.csv"), "--db", str(path)]) == 0
    assert main(["db", "export", str(tmp_path / "b.csv"), "--db", str(path)]) == 0
    assert (tmp_path / "a.csv").read_text() == (tmp_path / "b.csv").read_text()
    capsys.readouterr()
    assert main(["db", "export", "--db", str(path)]) == 1
    _one_line_error(capsys, "FILE or -o FILE")
