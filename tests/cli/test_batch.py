"""``db add`` as a batch: every failure recorded and the batch goes on; workers die with it; stale rows replaced."""

import multiprocessing
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from shapedna.cli.main import main
from shapedna.geometry.read_options import read_recipe
from shapedna.solve import Spectrum
from shapedna.store import Store


def _fake_compute(source, **kwargs):
    """Stands in for compute_spectrum in the workers (inherited by fork): fails as told by the source's name."""
    if source == "exits":
        sys.exit(1)  # as meshio does on some files
    if source == "eats-memory":
        raise MemoryError
    if source == "kills-its-worker":
        os.kill(os.getpid(), signal.SIGKILL)
    i = len(source)
    return Spectrum(np.arange(kwargs["k"]) * (1.0 + i / 10), 1, 10, "neumann", 1.0, source=source, source_hash=source)


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="the workers inherit the patch")
@pytest.mark.parametrize("jobs", ["1", "2"])
def test_every_failure_is_recorded_and_the_batch_goes_on(jobs, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("shapedna.compute.compute_spectrum", _fake_compute)  # what compute_one calls
    monkeypatch.setattr("shapedna.batch.local.WORKER_START_METHOD", "fork")  # forked workers inherit the fake
    db = str(tmp_path / "b.sqlite")
    sources = ["good", "exits", "eats-memory", "also-good"] + (["kills-its-worker", "last"] if jobs == "2" else [])
    assert main(["db", "add", *sources, "--db", db, "-k", "5", "--jobs", jobs]) == 1
    out = capsys.readouterr().out
    good = len(sources) - (3 if jobs == "2" else 2)
    assert f"# {good} stored, {len(sources) - good} failed" in out
    with Store(db) as store:
        failures = dict(store.failures())
        assert sorted(r.name for r in store.all()) == sorted(s for s in sources if s not in failures)
    assert "sys.exit(1)" in failures["exits"] and "out of memory" in failures["eats-memory"]
    if jobs == "2":
        assert "worker process computing it died" in failures["kills-its-worker"]


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_workers_die_when_db_add_is_killed(tmp_path):
    shapes = [f"sphere:radius={1 + i / 10}" for i in range(8)]
    argv = [sys.executable, "-m", "shapedna", "db", "add", *shapes, "--db", str(tmp_path / "k.sqlite")]
    argv += ["-p", "3", "-k", "40", "--resolution", "5", "--jobs", "2"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src")}
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        deadline = time.time() + 60
        while len(workers := _children(proc.pid)) < 2 and time.time() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert len(workers) >= 2, "the workers did not start"
        time.sleep(0.3)  # past the initializer, computing
        proc.send_signal(signal.SIGKILL)  # no clean-up of any kind
    finally:
        proc.kill()
        proc.wait()
    deadline = time.time() + 5
    while any(map(_alive, workers)) and time.time() < deadline:
        time.sleep(0.05)
    alive = [w for w in workers if _alive(w)]
    for w in alive:  # do not leave them behind, whatever the result
        os.kill(w, signal.SIGKILL)
    assert not alive, f"workers {alive} outlived their killed parent"


def test_rows_computed_before_recipes_are_recomputed_only_when_the_input_reads_as_other_geometry(tmp_path, capsys):
    mesh = tmp_path / "two.off"
    mesh.write_text("OFF\n5 4 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.5 0\n3 0 1 4\n3 1 2 4\n3 2 3 4\n3 3 0 4\n")
    db = str(tmp_path / "r.sqlite")
    argv = ["db", "add", str(mesh), "--db", db, "-k", "3", "--tags", "mine"]
    assert main(argv) == 0
    with Store(db) as store:
        (row,) = store.all()
    right = row.spectrum.source_hash
    assert main(argv) == 0 and "0 stored, 0 failed, 1 already there" in capsys.readouterr().out  # same geometry
    with sqlite3.connect(db) as con:  # as if stored before the reading changed (welding), without a recipe
        con.execute("UPDATE spectra SET content_hash = 'read-the-old-way', recipe = ''")
    assert main(argv) == 0
    assert f"stored  {mesh} as #{row.id} (replacing a stale row: #{row.id})" in capsys.readouterr().out
    with Store(db) as store:
        (again,) = store.all()
    assert (again.id, again.tags, again.spectrum.source_hash) == (row.id, ("mine",), right)  # in place
    with sqlite3.connect(db) as con:  # a row read by the recipe these options read by is trusted as it is
        con.execute("UPDATE spectra SET content_hash = 'other', recipe = ?", (read_recipe(),))
    assert main(argv) == 0 and "1 already there" in capsys.readouterr().out
    with sqlite3.connect(db) as con:  # read by another recipe (an older reader), other geometry: recomputed
        con.execute("UPDATE spectra SET content_hash = 'other', recipe = 'read-v1;weld'")
    assert main(argv) == 0 and "replacing a stale row" in capsys.readouterr().out
    with Store(db) as store:
        (again,) = store.all()
    assert (again.spectrum.source_hash, again.spectrum.recipe) == (right, read_recipe())


def test_a_shape_stored_meanwhile_by_another_run_is_already_there_not_stored_twice(tmp_path, capsys, monkeypatch):
    from shapedna.store import Store

    db = str(tmp_path / "race.sqlite")
    argv = ["db", "add", "sphere", "torus", "--db", db, "-k", "4", "--resolution", "3", "--no-estimate-errors"]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert first.count("stored  ") == 2
    # the second run planned before the first stored (as two concurrent runs do): its plan is everything
    monkeypatch.setattr("shapedna.batch.plan_additions", lambda store, sources, options: (list(sources), {}))
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.count("already there  ") == 2 and "stored  " not in out and "# 0 stored" in out
    assert out.count("stored meanwhile by another run") == 2
    with Store(db) as store:
        assert len(store) == 2


def test_two_inputs_of_the_same_geometry_in_one_run_are_stored_once_and_said_so(tmp_path, capsys):
    from shapedna.geometry.meshing.polyhedra import icosphere

    mesh = icosphere(resolution=2)
    text = f"OFF\n{mesh.n_points} {len(mesh.cells)} 0\n" + "".join(f"{x} {y} {z}\n" for x, y, z in mesh.points)
    text += "".join(f"3 {a} {b} {c}\n" for a, b, c in mesh.cells)
    one, two = tmp_path / "one.off", tmp_path / "two.off"
    one.write_text(text)
    two.write_text(text)
    db = str(tmp_path / "twice.sqlite")
    assert main(["db", "add", str(one), str(two), "--db", db, "-k", "4", "--no-estimate-errors"]) == 0
    out = capsys.readouterr().out
    assert f"already there  {two} as #1 (the same shape as {one})" in out and "another run" not in out
    assert "# 1 stored, 0 failed, 1 already there; 1 shapes" in out


def test_a_failure_line_names_the_input_once(tmp_path, capsys):
    bad = tmp_path / "broken.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")  # truncated
    assert main(["db", "add", str(bad), "--db", str(tmp_path / "s.sqlite"), "-k", "3"]) == 1
    line = next(x for x in capsys.readouterr().out.splitlines() if "failed  " in x)
    assert line.count(str(bad)) == 1, line


def test_db_add_resumes_only_inputs_read_the_same_way(tmp_path, capsys):
    """The recipe holds every reading option: another --resolution is another reading (it was skipped)."""
    db = str(tmp_path / "r.sqlite")
    base = ["db", "add", "sphere", "--db", db, "-k", "4", "--no-estimate-errors"]
    assert main([*base, "--resolution", "3"]) == 0
    capsys.readouterr()
    assert main([*base, "--resolution", "4"]) == 0
    assert "1 stored, 0 failed, 0 already there" in capsys.readouterr().out
    assert main([*base, "--resolution", "4"]) == 0
    assert "0 stored, 0 failed, 1 already there" in capsys.readouterr().out
    with Store(db) as store:
        recipes = sorted(r.spectrum.recipe for r in store.all())
    assert recipes == ["read-v4;weld=manifold;resolution=3", "read-v4;weld=manifold;resolution=4"]
    # a mesh file read with another --h: the same geometry (its content hash), so nothing to compute
    from shapedna import load_shape

    ico = load_shape("icosphere:resolution=1")
    mesh = tmp_path / "ico.off"
    lines = [f"OFF\n{len(ico.points)} {len(ico.cells)} 0"] + [" ".join(map(repr, map(float, p))) for p in ico.points]
    mesh.write_text("\n".join(lines + [f"3 {a} {b} {c}" for a, b, c in ico.cells]) + "\n")
    add = ["db", "add", str(mesh), "--db", db, "-k", "4", "--no-estimate-errors"]
    assert main(add) == 0 and main([*add, "--h", "0.1"]) == 0
    assert "0 stored, 0 failed, 1 already there" in capsys.readouterr().out.splitlines()[-1]


def test_the_worker_refuses_a_cad_time_limit_that_is_not_positive_in_one_line():
    from shapedna.batch import compute_one
    from shapedna.geometry.cad import session
    from shapedna.geometry.read_options import ReadOptions

    source, spectrum, error = compute_one("sphere", read=ReadOptions(cad_time_limit=120, resolution=3), k=3)
    assert spectrum is not None and error is None
    assert session.PROBE_TIME_LIMIT == 300.0  # a read option, not a setting of the process
    source, spectrum, error = compute_one("sphere", cad_time_limit=0, k=3, resolution=3)
    assert (source, spectrum) == ("sphere", None) and error == "the CAD time limit must be positive seconds, got 0"
