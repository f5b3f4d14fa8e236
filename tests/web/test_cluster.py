"""``shapedna serve --scheduler``: the jobs on a real Dask cluster (a LocalCluster of worker processes)."""

from __future__ import annotations

import json
import time

import pytest

from shapedna.cli.main import main
from tests.servers import local_cluster

from .conftest import FORM, Server

pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning")

NAN_MESH = b"OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n"


def test_jobs_on_a_dask_cluster_get_the_bytes_report_phases_and_equal_the_cli(seeded_store, shapes, tmp_path):
    with local_cluster(n_workers=1) as cluster:
        server = Server(seeded_store, tmp_path / "state", token=None, args=("--scheduler", cluster.scheduler_address))
        try:
            held_out = shapes["held-out"]
            job = server.wait(server.submit({"file": (held_out.name, held_out.read_bytes())}).json()["id"], 120)
            assert job["state"] == "done", job
            out = tmp_path / "cli.json"
            argv = ["spectrum", str(held_out), "-k", FORM["k"], "-p", FORM["degree"], "--estimate-errors"]
            argv += ["-o", str(out)]
            assert main(argv) == 0
            assert job["result"]["spectrum"]["eigenvalues"] == json.loads(out.read_text())["eigenvalues"]
            assert job["result"]["identification"]["verdict"] == "copy"
            bad = server.wait(server.submit({"file": ("x.off", NAN_MESH)}).json()["id"], 60)
            assert bad["state"] == "failed" and "non-finite coordinates" in bad["error"]
            assert "Traceback" not in bad["error"]
            # a long job: its phases arrive as Dask events; cancelled, it ends at once
            slow = server.submit(spec="sphere:resolution=24", degree="3", k="30").json()["id"]
            deadline, phase = time.monotonic() + 60, "queued"
            while phase not in ("assembling", "factorizing", "eigensolve") and time.monotonic() < deadline:
                phase = server.client.get(f"/api/v1/jobs/{slow}").json()["phase"]
                time.sleep(0.05)
            assert phase in ("assembling", "factorizing", "eigensolve")
            assert server.client.delete(f"/api/v1/jobs/{slow}").json() == {"cancelled": True}
            assert server.client.get(f"/api/v1/jobs/{slow}").json()["state"] == "cancelled"
        finally:
            server.stop()
