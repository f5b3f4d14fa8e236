"""`db add` at scale, against real servers: --jobs and a Dask cluster agree bit for bit, into SQLite and PostgreSQL;
concurrent writers, a killed worker and a restarted database lose nothing and store nothing twice."""

import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from shapedna.batch import WORKER_DIED
from shapedna.cli.main import main
from shapedna.store import open_store
from tests.servers import PrivatePostgres, local_cluster, subprocess_env, time_limit, wait_until

pytestmark = pytest.mark.servers

TINY = ["sphere", "torus", "ellipsoid:a=1,b=1,c=1.5", "sphere:radius=2", "cube"]
TINY_OPTIONS = ["-p", "2", "-k", "8", "--resolution", "2"]
#: Shapes of ~0.2 s each, so that a batch is still running when something is done to it.
SLOW = [f"sphere:radius={1 + i / 10}" for i in range(6)]
SLOW_OPTIONS = ["-p", "2", "-k", "30", "--resolution", "5"]


@pytest.fixture(scope="module")
def cluster():
    """A 2-worker LocalCluster for this module only (closed when it ends)."""
    with local_cluster(2) as c:
        yield c


@pytest.fixture(autouse=True)
def _guard():
    with time_limit(150):
        yield


def _contents(location, query):
    with open_store(location, readonly=True) as db:
        rows = {r.name: r.spectrum.eigenvalues.tobytes() for r in db.all()}
        assert len(rows) == len(db)  # every source once
        hits = db.query(query, top=10, normalization="slope")
        ranked = sorted((d, h.name) for d, h in hits)  # exact ties (scaled copies) are ordered by id, which differs
        assert [d for d, _ in ranked] == [d for d, _ in hits]
        return rows, ranked, db.failures()


def test_jobs_and_dask_give_bit_identical_stores_in_sqlite_and_postgres(tmp_path, pg_database, request, capsys):
    from tests.servers import fresh_schema

    stores = {
        "sqlite --jobs 1": (str(tmp_path / "j1.sqlite"), ["--jobs", "1"]),
        "sqlite --jobs 2": (str(tmp_path / "j2.sqlite"), ["--jobs", "2"]),
        "postgres --jobs 1": (fresh_schema(pg_database), ["--jobs", "1"]),
        "postgres --jobs 2": (fresh_schema(pg_database), ["--jobs", "2"]),
        "postgres --scheduler local": (fresh_schema(pg_database), ["--scheduler", "local"]),
    }
    for db, how in stores.values():  # the process pools (fork) before any cluster thread runs
        if "--jobs" in how:
            assert main(["db", "add", *TINY, "--db", db, *TINY_OPTIONS, *how]) == 0
    address = request.getfixturevalue("cluster").scheduler_address
    stores["sqlite --scheduler tcp://"] = (str(tmp_path / "d.sqlite"), ["--scheduler", address])
    for db, how in stores.values():
        if "--scheduler" in how:
            assert main(["db", "add", *TINY, "--db", db, *TINY_OPTIONS, *how]) == 0
    capsys.readouterr()
    with open_store(stores["sqlite --jobs 1"][0]) as db:
        query = next(r.spectrum for r in db.all() if r.name == "sphere")
    reference, ranking, _ = _contents(stores["sqlite --jobs 1"][0], query)
    assert sorted(reference) == sorted(TINY) and ranking[0][0] < 1e-12 < ranking[-1][0]
    for name, (db, _) in stores.items():
        rows, hits, failures = _contents(db, query)
        assert rows == reference, name  # the eigenvalues' bytes
        assert hits == ranking, name  # names and distances, exactly
        assert failures == []
    import distributed

    from shapedna.batch import add_shapes
    from shapedna.store import distributed as old

    with distributed.Client(address) as client, open_store(tmp_path / "api.sqlite") as db:  # the Python API
        ids, failures = add_shapes(db, [*TINY, "no-such-shape"], client=client, k=8, degree=2, resolution=2)
        with pytest.warns(DeprecationWarning, match="moved to shapedna.batch.add_shapes"):  # the old import
            assert old.add_shapes(db, TINY, client=client, k=8, degree=2, resolution=2) == ([], [])  # all there
        assert len(ids) == len(TINY) and [f[0] for f in failures] == ["no-such-shape"]
    rows, hits, _ = _contents(str(tmp_path / "api.sqlite"), query)
    assert rows == reference and hits == ranking
    assert main(["db", "add", *TINY, "--db", stores["postgres --scheduler local"][0], *TINY_OPTIONS,
                 "--scheduler", address]) == 0  # fmt: skip
    assert "0 stored, 0 failed, 5 already there" in capsys.readouterr().out  # resumes: nothing recomputed


def test_two_concurrent_db_add_into_one_postgres_store(pg_url, tmp_path):
    shapes = [f"sphere:radius={1 + i / 10}" for i in range(9)]
    runs = [shapes[:6], shapes[3:][::-1]]  # overlapping, met from both ends
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "shapedna", "db", "add", *run, "--db", pg_url, "-k", "6", "--resolution", "2"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=subprocess_env(),
            cwd=tmp_path,
        )
        for run in runs
    ]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    assert list(tmp_path.iterdir()) == []  # a store URL is not a path: no "postgresql:" folder appears
    with open_store(pg_url, readonly=True) as db:
        names = [r.name for r in db.all()]
        assert sorted(names) == sorted(shapes) and db.failures() == []  # nothing lost, nothing twice


def test_a_worker_killed_mid_batch_loses_nothing(pg_url, cluster):
    import distributed

    with distributed.Client(cluster.scheduler_address) as client:
        workers = list(client.run(os.getpid).values())
    argv = [sys.executable, "-m", "shapedna", "db", "add", *SLOW, "--db", pg_url, *SLOW_OPTIONS]
    argv += ["--scheduler", cluster.scheduler_address]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=subprocess_env())
    try:

        def stored() -> int:
            with open_store(pg_url) as db:
                return len(db)

        assert wait_until(lambda: stored() >= 1, 60, step=0.1), "nothing was stored"
        os.kill(workers[0], signal.SIGKILL)  # mid-task: both workers are busy with ~0.3 s shapes
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    with open_store(pg_url, readonly=True) as db:
        names, failed = [r.name for r in db.all()], dict(db.failures())
    if proc.returncode != 0:  # the task was given up (its workers kept dying): a rerun completes it
        assert failed and set(failed) <= set(SLOW), err
        assert set(failed.values()) == {WORKER_DIED}, failed  # filed as a dead worker, not as a task's error
        assert subprocess.run(argv, capture_output=True, env=subprocess_env(), timeout=120).returncode == 0
        with open_store(pg_url, readonly=True) as db:
            names = [r.name for r in db.all()]
    assert sorted(names) == sorted(SLOW), (out, err)  # every shape exactly once


def test_the_database_restarted_mid_batch_is_one_line_and_a_rerun_completes():
    server = PrivatePostgres()
    try:
        server.start()
        argv = [sys.executable, "-m", "shapedna", "db", "add", *SLOW, "--db", server.url, *SLOW_OPTIONS]
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=subprocess_env())

        def stored() -> int:
            with open_store(server.url) as db:
                return len(db)

        try:
            assert wait_until(lambda: stored() >= 1, 60, step=0.1), "nothing was stored"
            server.stop()
            server.start()
            out, err = proc.communicate(timeout=120)
        finally:
            proc.kill()
        assert proc.returncode == 1, (out, err)
        (line,) = err.strip().splitlines()
        assert line.startswith(f"shapedna: error: store {server.url}") and "run the command again" in line
        done = stored()
        assert 1 <= done < len(SLOW)
        again = subprocess.run(argv, capture_output=True, text=True, env=subprocess_env(), timeout=120)
        assert again.returncode == 0, again.stderr
        assert f"{len(SLOW) - done} stored, 0 failed, {done} already there" in again.stdout
        with open_store(server.url, readonly=True) as db:
            assert sorted(r.name for r in db.all()) == sorted(SLOW)
            assert all(np.isfinite(r.spectrum.eigenvalues).all() for r in db.all())
    finally:
        server.close()


def test_a_local_cluster_keeps_dasks_start_up_chatter_to_itself(caplog):
    """`--scheduler local` printed 33 INFO lines of the in-process scheduler; now only -vv shows them."""
    import logging

    pytest.importorskip("distributed")
    from shapedna.batch import cluster_client

    before = logging.getLogger("distributed").level
    with caplog.at_level(logging.INFO), cluster_client("local", n_workers=1) as client:
        assert client.submit(lambda x: x + 1, 1).result() == 2
    chatter = [r for r in caplog.records if r.name.startswith("distributed") and r.levelno < logging.WARNING]
    assert not chatter, [r.getMessage() for r in chatter[:3]]
    assert logging.getLogger("distributed").level == before  # the levels are given back
