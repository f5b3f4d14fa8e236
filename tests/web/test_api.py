"""The JSON API against a real ``shapedna serve`` process, with a real HTTP client (httpx)."""

from __future__ import annotations

import json
import os
import secrets
import signal
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from shapedna.cli.main import main

from .conftest import FORM, Server, ellipsoid, write_off

pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning")

#: A job that runs for several seconds (a spec: through the spec parser, never a path), stopped long before it ends.
SLOW = {"spec": "sphere:resolution=24", "degree": "3", "k": "30"}


def cli_spectrum(path, tmp_path, *extra: str) -> dict:
    """What ``shapedna spectrum`` writes for ``path`` with the service's form (k, degree, error estimates)."""
    out = tmp_path / f"cli-{secrets.token_hex(4)}.json"
    argv = ["spectrum", str(path), "-k", FORM["k"], "--degree", FORM["degree"], "--estimate-errors", "-o", str(out)]
    assert main([*argv, *extra]) == 0
    return json.loads(out.read_text())


def upload(path):
    return {"file": (path.name, path.read_bytes(), "application/octet-stream")}


def test_schema_page_and_headers(server):
    schema = server.client.get("/api/v1/openapi.json").json()
    assert {"/api/v1/jobs", "/api/v1/jobs/{job_id}", "/api/v1/shapes", "/api/v1/map"} <= set(schema["paths"])
    page = server.client.get("/")
    csp = page.headers["content-security-policy"]
    assert "script-src 'self'" in csp and "unsafe-eval" not in csp and "default-src 'none'" in csp
    assert "http://" not in page.text and "https://" not in page.text  # nothing loaded from outside the server
    js = server.client.get("/static/plotly.min.js")
    assert js.status_code == 200 and js.text.startswith("/**\n* plotly.js")
    assert (
        "access-control-allow-origin" not in server.client.get("/api/v1/health", headers={"Origin": "http://x"}).headers
    )
    assert server.client.get("/static/../../conftest.py").status_code == 404


def test_an_upload_is_the_clis_spectrum_bit_for_bit_and_a_disguised_copy_is_identified(server, shapes, tmp_path):
    r = server.submit(upload(shapes["held-out"]))
    assert r.status_code == 202, r.text
    job = server.wait(r.json()["id"])
    assert job["state"] == "done", job
    got, cli = job["result"]["spectrum"], cli_spectrum(shapes["held-out"], tmp_path)
    assert got["eigenvalues"] == cli["eigenvalues"] and got["errors"] == cli["errors"]  # floats round-trip in JSON
    assert got["source"] == "held-out.off" and got["source_hash"] == cli["source_hash"]
    ident = job["result"]["identification"]
    assert ident["verdict"] == "copy" and ident["match"]["source"].endswith("ellipsoid-b.off")
    assert ident["runner_up"] is not None and ident["runner_up"]["decision"] == "different"
    # the viewer's binary: the mesh and the lowest eigenfunctions at its vertices
    raw = server.client.get(f"/api/v1/jobs/{job['id']}/view").content
    n = int.from_bytes(raw[:4], "little")
    header = {h["name"]: h for h in json.loads(raw[4 : 4 + n])}
    base = 4 + n
    v = header["vertices"]
    vertices = np.frombuffer(raw, np.float32, v["shape"][0] * 3, base + v["offset"]).reshape(-1, 3)
    assert vertices.shape == (162, 3)
    values = np.frombuffer(raw, np.float32, 12 * 162, base + header["values"]["offset"]).reshape(12, 162)
    assert np.ptp(values[0]) < 1e-5 * np.abs(values[0]).max()  # the constant Neumann mode
    assert np.ptp(values[1]) > 0.1 * np.abs(values[1]).max()


def test_job_phases_come_from_the_library_hook(server, tmp_path):
    big = write_off(tmp_path / "fine.off", *ellipsoid(1.0, 1.3, 0.7, subdivisions=5))  # 10k vertices
    job_id = server.submit(upload(big), degree="2").json()["id"]
    seen = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        job = server.client.get(f"/api/v1/jobs/{job_id}").json()
        if not seen or seen[-1] != job["phase"]:
            seen.append(job["phase"])
        if job["state"] in ("done", "failed"):
            break
        time.sleep(0.01)
    assert job["state"] == "done" and seen[-1] == "done"
    order = ["reading", "assembling", "factorizing", "eigensolve", "error estimate", "identifying", "done"]
    assert [p for p in order if p in seen] == [p for p in seen if p in order]  # the phases seen come in order
    assert {"assembling", "eigensolve"} & set(seen) and any(p.startswith("error estimate") for p in seen)


def test_storing_needs_the_token(server, shapes, seeded_store, tmp_path):
    for token in (None, "wrong-token-of-some-length"):
        r = server.submit(upload(shapes["torus-a"]), store=True, token=token)
        assert r.status_code == 403 and "token" in r.json()["error"]
    readonly = Server(seeded_store, tmp_path / "state", token=None, args=("--job-time-limit", "1"))
    try:
        r = readonly.submit(upload(shapes["torus-a"]), store=True, token=server.token)
        assert r.status_code == 403 and "read-only" in r.json()["error"]
        assert readonly.client.get("/api/v1/health").json()["stores"] is False
        late = readonly.wait(readonly.submit(**SLOW).json()["id"])  # past --job-time-limit: its worker killed
        assert late["state"] == "failed" and "time limit (1 s)" in late["error"]
        assert readonly.wait(readonly.submit(upload(shapes["torus-a"])).json()["id"])["state"] == "done"
    finally:
        readonly.stop()


@pytest.mark.parametrize(
    ("name", "content", "status", "says"),
    [
        ("notes.txt", b"hello", 400, "not a file the service reads"),
        ("part.stl", b"\x00" * 90, 400, "neither a text STL"),
        ("mesh.off", b"OFF\x00\x01\x02", 400, "binary data"),
        ("picture.png", b"GIF89a....", 400, "does not start as a .png"),
        ("big.off", b"OFF\n" + b"0 " * (600 * 1024), 413, "larger than the service's limit"),
    ],
)
def test_uploads_are_checked_by_suffix_content_and_size(server, name, content, status, says):
    r = server.submit({"file": (name, content, "application/octet-stream")})
    assert r.status_code == status and says in r.json()["error"], r.text
    assert "Traceback" not in r.text


@pytest.mark.parametrize("spec", ["../../etc/passwd", "/etc/passwd", "polygon:/etc/passwd", "sphere;rm -rf /"])
def test_no_string_from_a_client_is_opened_as_a_path(server, spec):
    r = server.submit(spec=spec)
    assert r.status_code == 400 and "Traceback" not in r.text, r.text


def test_an_upload_without_a_length_is_counted_while_it_streams(server):
    boundary = "shapedna-test-boundary"
    head = (
        f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="big.off"\r\n'
        "Content-Type: application/octet-stream\r\n\r\nOFF\n"
    ).encode()

    def body():  # chunked: no Content-Length for the server to refuse up front
        yield head
        for _ in range(20):
            yield b"0 " * 65536
        yield f"\r\n--{boundary}--\r\n".encode()

    headers = {"Content-Type": f"multipart/form-data; boundary={boundary}"}
    r = server.client.post("/api/v1/jobs", content=body(), headers=headers)
    assert r.status_code == 413 and "larger than the service's limit (1 MiB)" in r.json()["error"]


def test_a_client_file_name_is_only_a_label(server, shapes, tmp_path):
    r = server.submit({"file": ("../../../evil.off", shapes["torus-b"].read_bytes(), "text/plain")})
    job = server.wait(r.json()["id"])
    assert job["state"] == "done" and job["result"]["spectrum"]["source"] == "evil.off"
    assert not any((p / "evil.off").exists() for p in (server.state, server.state.parent, server.state.parent.parent))


def test_a_bad_mesh_fails_its_job_with_the_clis_line(server, tmp_path, capsys):
    bad = tmp_path / "nan.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n")
    job = server.wait(server.submit(upload(bad)).json()["id"])
    assert main(["spectrum", str(bad), "-k", "3"]) == 1
    cli_line = capsys.readouterr().err.strip().removeprefix("shapedna: error: ")
    assert job["state"] == "failed" and job["error"] == cli_line.replace(str(bad), "nan.off")
    assert "Traceback" not in json.dumps(job)


def test_a_killed_worker_fails_its_job_and_the_service_goes_on(server, shapes, tmp_path):
    job_id = server.submit(**SLOW).json()["id"]
    server.wait(job_id, until=("running",))
    time.sleep(0.5)
    for pid in server.worker_pids():
        os.kill(pid, signal.SIGKILL)
    job = server.wait(job_id)
    assert job["state"] == "failed" and "killed (SIGKILL" in job["error"]
    again = server.wait(server.submit(upload(shapes["torus-b"])).json()["id"])
    assert again["state"] == "done"


def test_a_job_can_be_cancelled(server, tmp_path):
    job_id = server.submit(**SLOW).json()["id"]
    server.wait(job_id, until=("running",))
    assert server.client.delete(f"/api/v1/jobs/{job_id}").json() == {"cancelled": True}
    job = server.wait(job_id)
    assert job["state"] == "cancelled" and job["result"] is None
    assert server.client.delete(f"/api/v1/jobs/{job_id}").json() == {"cancelled": False}


def test_verify_and_compare_two_uploads_as_the_cli_does(server, shapes, capsys):
    pair = (shapes["ellipsoid-b"], shapes["held-out"])
    files = [("file", (p.name, p.read_bytes())) for p in pair]
    job = server.wait(server.submit(files, mode="verify", degree="3").json()["id"])  # P3: bounds within τ = 0.001
    assert main(["verify", *map(str, pair), "-k", FORM["k"], "--degree", "3", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert job["state"] == "done" and job["result"]["verification"]["verdict"] == cli["verdict"] == "preserved"
    assert job["result"]["verification"]["decision"] == cli["decision"]
    files = [("file", (p.name, p.read_bytes())) for p in (shapes["ellipsoid-b"], shapes["torus-a"])]
    job = server.wait(server.submit(files, mode="compare").json()["id"])
    assert job["state"] == "done" and job["result"]["comparison"]["verdict"] == "different shapes"


def test_shapes_nearest_and_the_map_agree_with_the_library_and_the_cli(server, seeded_store, tmp_path, capsys):
    from shapedna.store import open_store
    from shapedna.store.collection_map import collection_map

    page = server.client.get("/api/v1/shapes", params={"offset": 1, "limit": 2}).json()
    with open_store(seeded_store, readonly=True) as db:
        assert page["total"] == len(db) and [s["id"] for s in page["shapes"]] == [r.id for r in db.all()[1:3]]
        first = db.all()[0]
        expected = [(d, r.id) for d, r in db.query(first.spectrum, top=4) if r.id != first.id]
        stored_map = collection_map(db)
    one = server.client.get(f"/api/v1/shapes/{first.id}").json()
    assert one["spectrum"]["eigenvalues"] == first.spectrum.eigenvalues.tolist()
    near = server.client.get(f"/api/v1/shapes/{first.id}/nearest", params={"n": 3}).json()["nearest"]
    assert [(h["distance"], h["id"]) for h in near] == expected[:3]
    assert server.client.get("/api/v1/shapes/99999").status_code == 404
    bad = server.client.get("/api/v1/shapes", params={"offset": "abc"})  # FastAPI's own check, in the same form
    assert bad.status_code == 400 and bad.json() == {"error": "offset: Input should be a valid integer, unable to "
                                                     "parse string as an integer"}  # fmt: skip
    m = server.client.get("/api/v1/map").json()
    assert m["ids"] == stored_map.ids.tolist() and m["method"] == "classical MDS"
    np.testing.assert_allclose(np.c_[m["x"], m["y"]], stored_map.coords, rtol=0, atol=1e-12)
    assert server.client.get("/api/v1/map").json()["cached"] is True
    assert main(["db", "mds", "--db", str(seeded_store), "-o", str(tmp_path / "map.png")]) == 0
    lines = [x.split() for x in capsys.readouterr().out.splitlines() if not x.startswith("#")]
    assert [int(i) for i, *_ in lines] == stored_map.ids.tolist()
    np.testing.assert_allclose([[float(a), float(b)] for *_, a, b in lines], stored_map.coords, atol=1e-5, rtol=1e-5)


def test_twenty_concurrent_uploads_all_finish_or_get_429_and_each_shape_is_stored_once(server, tmp_path):
    from shapedna.store import open_store

    distinct = [write_off(tmp_path / f"e{i}.off", *ellipsoid(1.0, 1.0 + 0.1 * i, 1.5, 1)) for i in range(10)]
    uploads = distinct * 2

    refused = []

    def one(path):
        for _ in range(200):  # a bounded client: retries a 429 after its Retry-After
            r = server.submit(upload(path), store=True, token=server.token, k="6")
            if r.status_code != 429:
                break
            refused.append(r.json()["error"])
            time.sleep(float(r.headers["retry-after"]) / 10)
        assert r.status_code == 202, r.text
        return path, server.wait(r.json()["id"]), r

    before = server.client.get("/api/v1/map").json()
    busy = [server.submit(**SLOW).json()["id"] for _ in range(2)]  # both workers busy: the queue of 4 must fill
    for job_id in busy:
        server.wait(job_id, until=("running",))
    with ThreadPoolExecutor(20) as pool:
        pending = [pool.submit(one, path) for path in uploads]
        deadline = time.monotonic() + 30
        while len(refused) < 5 and time.monotonic() < deadline:
            time.sleep(0.02)
        for job_id in busy:  # free the workers (killed and replaced): the queue drains
            server.client.delete(f"/api/v1/jobs/{job_id}")
        results = [f.result() for f in pending]
    after = server.client.get("/api/v1/map").json()  # the store changed: the cached map is not served
    assert after["cached"] is False and len(after["ids"]) == len(before["ids"]) + 10
    assert all(job["state"] == "done" for _, job, _ in results), [j["error"] for _, j, _ in results]
    assert len(refused) >= 5 and "jobs are waiting" in refused[0]  # the queue of 4 was full: 429, then a retry
    for path in distinct:
        cli = cli_spectrum(path, tmp_path, "-k", "6")
        for p, job, _ in results:
            if p == path:
                assert job["result"]["spectrum"]["eigenvalues"] == cli["eigenvalues"]
    hashes = {job["result"]["spectrum"]["source_hash"] for _, job, _ in results}
    assert len(hashes) == 10
    with open_store(server.db, readonly=True) as db:
        stored = [r for r in db.all() if r.spectrum.source_hash in hashes]
    assert len(stored) == 10  # each distinct shape once, though each was sent twice
    assert sum(job["result"]["stored"] for _, job, _ in results) == 10


def test_a_restart_loses_nothing_stored_and_fails_the_jobs_that_were_running(seeded_store, shapes, tmp_path):
    import shutil

    db = tmp_path / "copy.sqlite"
    shutil.copy(seeded_store, db)
    token = tmp_path / "token"
    token.write_text(secrets.token_hex(24))
    first = Server(db, tmp_path / "state", token=token)
    try:
        done = first.wait(first.submit(upload(shapes["held-out"]), store=True, token=first.token).json()["id"])
        assert done["state"] == "done" and done["result"]["stored"] is True
        running = first.submit(**SLOW).json()["id"]
        first.wait(running, until=("running",))
    finally:
        first.stop(signal.SIGKILL)  # the hardest stop: no shutdown at all
    second = Server(db, tmp_path / "state", token=token)
    try:
        job = second.client.get(f"/api/v1/jobs/{running}").json()
        assert job["state"] == "failed" and "the service stopped while this job was running" in job["error"]
        assert second.client.get(f"/api/v1/jobs/{done['id']}").json()["state"] == "done"
        shape = second.client.get(f"/api/v1/shapes/{done['result']['shape_id']}").json()
        assert shape["spectrum"]["eigenvalues"] == done["result"]["spectrum"]["eigenvalues"]
        assert second.client.get(f"/api/v1/shapes/{done['result']['shape_id']}/view").status_code == 200
    finally:
        second.stop()


def test_a_tampered_option_is_a_clear_400(server, shapes):
    for fields, says in [({"k": "x"}, "k must be an integer"), ({"k": "0"}, "k must be between"),
                         ({"bc": "robin"}, "bc must be"), ({"mode": "eval"}, "mode must be")]:  # fmt: skip
        r = server.submit(upload(shapes["torus-a"]), **fields)
        assert r.status_code == 400 and says in r.json()["error"], r.text
    bad_degree = server.wait(server.submit(upload(shapes["torus-a"]), degree="99").json()["id"])
    assert bad_degree["state"] == "failed" and "degree" in bad_degree["error"]
