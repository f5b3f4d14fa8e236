"""The PostgreSQL store, against a real server: the SQLite store's semantics, exact copies, secrets kept."""

import dataclasses

import numpy as np
import pytest

from shapedna.cli.main import main
from shapedna.errors import NotInStoreError, StoreError
from shapedna.solve import Spectrum
from shapedna.store import Store, copy_store, open_store
from shapedna.store.postgres import PostgresStore, redact

pytestmark = pytest.mark.servers


def _spectrum(
    name: str, scale: float, *, wobble: float = 0.0, bc: str = "neumann", k: int = 8, has_boundary: bool = False
) -> Spectrum:
    """A made-up spectrum: fixed values times ``scale``, bent by ``wobble`` (a different shape)."""
    base = np.array([0.0, 1.0, 1.0, 2.5, 3.0, 4.75, 5.0, 6.0, 7.5, 8.0, 9.25, 10.0])[:k]
    if bc == "dirichlet":
        base = base + 0.5
    lam = (base + wobble * np.linspace(0, 1, k) ** 2) * scale
    return Spectrum(lam, 2, 100, bc, 1.0 / scale, has_boundary=has_boundary, source=name, source_hash=f"h-{name}")


def test_round_trip_dedup_failures_and_problem_kinds(pg_url):
    thirds = np.array([0.0, 1 / 3, 2 / 3, np.pi, np.nextafter(1.0, 2.0), 1e-300, 7.0, 1e300])
    exact = Spectrum(thirds, 3, 50, "neumann", 2.0, source="exact", source_hash="h-exact")
    with PostgresStore(pg_url) as db:
        made = [("a", 1.0, 0.0), ("b", 2.0, 0.01), ("c", 1.1, 0.1)]
        ids = {n: db.add(_spectrum(n, s, wobble=w), name=n, tags=("t",)) for n, s, w in made}
        sid = db.add(exact, name="x'); DROP TABLE spectra; --", tags=("o'brien",))  # data, never SQL text
        assert db.add(_spectrum("a", 1.0), name="again") == ids["a"] and len(db) == 4
        db.add(_spectrum("d", 1.0, bc="dirichlet", has_boundary=True), name="d")
        db.record_failure("broken.off", "a one-line reason")
    with open_store(pg_url, readonly=True) as db:  # another connection, read-only
        got = db.get(sid)
        assert got.spectrum.eigenvalues.tobytes() == thirds.tobytes()  # bit for bit
        assert (got.name, got.tags) == ("x'); DROP TABLE spectra; --", ("o'brien",))
        assert db.failures() == [("broken.off", "a one-line reason")]
        hits = db.query(_spectrum("a", 3.0), top=10, normalization="first")
        assert [h.name for _, h in hits] == ["a", "b", "c", "x'); DROP TABLE spectra; --"]  # not the Dirichlet one
        assert hits[0][0] < 1e-12
        with pytest.raises(StoreError, match="read-only"):
            db.remove(ids["a"])
        assert db.settings_of((2, False)) == [(2, 8, 3), (3, 8, 1)] and db.settings_of((2, True)) == [(2, 8, 1)]
    with PostgresStore(pg_url) as db:
        assert db.remove(ids["c"]) and not db.remove(ids["c"])
        with pytest.raises(NotInStoreError):
            db.get(ids["c"])


def test_the_query_matrix_follows_other_writers(pg_url):
    with PostgresStore(pg_url) as reader, PostgresStore(pg_url) as writer:
        writer.add(_spectrum("a", 1.0), name="a")
        assert [h.name for _, h in reader.query(_spectrum("a", 2.0), top=5)] == ["a"]
        writer.add(
            _spectrum("b", 1.0, wobble=0.01), name="b"
        )  # another connection writes: the reader's matrix is stale
        assert [h.name for _, h in reader.query(_spectrum("a", 2.0), top=5)] == ["a", "b"]
        writer.remove(1)
        assert [h.name for _, h in reader.query(_spectrum("a", 2.0), top=5)] == ["b"]


def test_a_newer_schema_is_refused_in_one_line(pg_url):
    import psycopg

    PostgresStore(pg_url).close()
    with psycopg.connect(pg_url, autocommit=True) as con:
        con.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    for readonly in (False, True):
        with pytest.raises(StoreError) as err:
            PostgresStore(pg_url, readonly=readonly)
        assert "store schema 99" in str(err.value) and "upgrade" in str(err.value) and "\n" not in str(err.value)
    with psycopg.connect(pg_url, autocommit=True) as con:
        assert con.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0] == "99"  # untouched


def test_a_schema_5_store_is_migrated_to_record_the_facts(pg_url):
    """Schema 6 adds the shape's facts: an older store gets the column, its rows read "not recorded"."""
    import psycopg

    with PostgresStore(pg_url) as db:
        old = db.add(_spectrum("a", 1.0), name="a")
    with psycopg.connect(pg_url, autocommit=True) as con:  # back to schema 5
        con.execute("ALTER TABLE spectra DROP COLUMN facts")
        con.execute("UPDATE meta SET value = '5' WHERE key = 'schema_version'")
    with PostgresStore(pg_url, readonly=True) as db:  # read as it is: no column, no migration
        assert db.schema_version == 5 and db.get(old).spectrum.polyhedral is None
    with PostgresStore(pg_url) as db:
        assert db.schema_version == 6 and db.get(old).spectrum.polyhedral is None
        new = db.add(dataclasses.replace(_spectrum("b", 1.0, wobble=0.01), polyhedral=True), name="b")
        assert db.get(new).spectrum.polyhedral is True


def test_the_password_never_shows(pg_url, tmp_path, capsys, monkeypatch):
    assert ":shapedna-test@" in pg_url  # the test role's password is in the URL
    shown = redact(pg_url)
    assert "shapedna-test" not in shown and ":***@" in shown
    mesh = tmp_path / "sq.off"
    mesh.write_text("OFF\n5 4 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.5 0\n3 0 1 4\n3 1 2 4\n3 2 3 4\n3 3 0 4\n")
    assert main(["db", "add", str(mesh), "sphere", "--db", pg_url, "-k", "4", "--resolution", "2"]) == 0
    assert main(["db", "list", "--db", pg_url]) == 0
    assert main(["db", "show", "1", "--db", pg_url]) == 0
    assert main(["db", "remove", "99", "--db", pg_url]) == 1
    assert main(["db", "export", "-", "--db", pg_url]) == 0
    wrong = pg_url.replace("shapedna-test", "not-the-password")
    assert main(["db", "list", "--db", wrong]) == 1
    out, err = capsys.readouterr()
    assert "shapedna-test" not in out + err and "not-the-password" not in err
    assert "refused the login" in err and len(err.strip().splitlines()) == 2  # remove's line, the login's line
    assert "postgresql://shapedna_test:***@" in out
    # the password from PGPASSWORD (or ~/.pgpass), not in the URL at all
    monkeypatch.setenv("PGPASSWORD", "shapedna-test")
    with PostgresStore(pg_url.replace(":shapedna-test@", "@")) as db:
        assert len(db) == 2 and "shapedna-test" not in "".join(map(str, db.raw_rows()))


def test_copy_between_sqlite_and_postgres_is_exact(pg_url, tmp_path, capsys):
    first, back = tmp_path / "a.sqlite", tmp_path / "b.sqlite"
    with Store(first) as db:
        for i in range(5):
            db.add(_spectrum(f"s{i}", 1.0 + i / 3, wobble=i / 10), name=f"s{i}", tags=("x", f"n{i}"))
        db.record_failure("bad", "why")
    assert main(["db", "copy", str(first), pg_url]) == 0
    assert main(["db", "copy", pg_url, str(back)]) == 0
    assert main(["db", "copy", str(first), pg_url]) == 0  # again: nothing new
    out = capsys.readouterr().out
    assert "# 5 copied, 0 already there" in out and "# 0 copied, 5 already there" in out
    with Store(first) as a, PostgresStore(pg_url) as p, Store(back) as b:
        rows_a, rows_p, rows_b = ([r for chunk in s.raw_rows() for r in chunk] for s in (a, p, b))
        assert rows_a == rows_p == rows_b  # every column, eigenvalue bytes and creation times included
        assert b.failures() == [("bad", "why")]
        assert copy_store(a, p) == (0, 5)


@pytest.mark.parametrize("backend", ["sqlite", "postgres"])
def test_a_page_of_the_listing_is_that_slice_of_all(backend, request, tmp_path):
    url = str(tmp_path / "s.sqlite") if backend == "sqlite" else request.getfixturevalue("pg_url")
    with open_store(url) as db:
        for i in range(7):
            db.add(_spectrum(f"s{i}", 1.0 + i, wobble=0.01 * i), name=f"s{i}")
        every = [r.id for r in db.all()]
        assert [r.id for r in db.page(2, 3)] == every[2:5] and [r.id for r in db.page(6, 10)] == every[6:]
        assert db.page(7, 5) == []
