"""A real ``shapedna serve`` process on 127.0.0.1 at a free port, over a store seeded by ``db add``.

The shapes are generated here (no data files): ellipsoids and tori of distinct proportions as OFF files,
and a held-out copy of one of them — rotated, moved and with its vertices renumbered, a disguised copy
whose spectrum is the original's up to rounding.
"""

from __future__ import annotations

import os
import secrets
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

SRC = str(Path(__file__).resolve().parents[2] / "src")
K = 16  # eigenvalues per job: enough informative values for a verdict ("copy" needs 10), quick jobs
FORM = {"k": str(K), "degree": "2"}


def write_off(path: Path, v: np.ndarray, f: np.ndarray) -> Path:
    lines = [f"OFF\n{len(v)} {len(f)} 0"] + [" ".join(repr(float(x)) for x in p) for p in v]
    path.write_text("\n".join(lines + [f"3 {a} {b} {c}" for a, b, c in f]) + "\n")
    return path


def ellipsoid(a: float, b: float, c: float, subdivisions: int = 2) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    return np.asarray(m.vertices) * [a, b, c], np.asarray(m.faces)


def torus(major: float, minor: float, n: int = 24, m: int = 12) -> tuple[np.ndarray, np.ndarray]:
    u, w = np.meshgrid(np.arange(n) * 2 * np.pi / n, np.arange(m) * 2 * np.pi / m, indexing="ij")
    v = np.stack(
        [(major + minor * np.cos(w)) * np.cos(u), (major + minor * np.cos(w)) * np.sin(u), minor * np.sin(w)], -1
    ).reshape(-1, 3)
    idx = lambda i, j: (i % n) * m + (j % m)  # noqa: E731
    faces = []
    for i in range(n):
        for j in range(m):
            faces += [(idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)), (idx(i, j), idx(i + 1, j + 1), idx(i, j + 1))]
    return v, np.array(faces)


def disguised(v: np.ndarray, f: np.ndarray, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """The same surface rotated, moved and renumbered."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    perm = rng.permutation(len(v))
    inverse = np.argsort(perm)
    return (v @ q.T + [3.0, -1.0, 2.0])[perm], inverse[f][rng.permutation(len(f))]


STORED = {
    "ellipsoid-a": ellipsoid(1.0, 1.0, 1.0),
    "ellipsoid-b": ellipsoid(1.0, 1.0, 1.8),
    "ellipsoid-c": ellipsoid(1.0, 1.6, 2.4),
    "torus-a": torus(1.0, 0.45),
    "torus-b": torus(1.0, 0.25),
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """A ``shapedna serve`` child process and an httpx client for it."""

    def __init__(self, db: Path, state: Path, *, token: Path | None, args: tuple[str, ...] = ()) -> None:
        import httpx

        self.db, self.state, self.token_file = db, state, token
        self.token = token.read_text().strip() if token else None
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        cmd = [sys.executable, "-m", "shapedna", "serve", "--db", str(db), "--port", str(self.port)]
        cmd += ["--state-dir", str(state), *args]
        if token:
            cmd += ["--token-file", str(token)]
        env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
        self.log = state.parent / f"serve-{self.port}.log"
        self.process = subprocess.Popen(cmd, env=env, stdout=self.log.open("w"), stderr=subprocess.STDOUT)
        self.client = httpx.Client(base_url=self.url, timeout=30)
        deadline = time.monotonic() + 60
        while True:
            try:
                if self.client.get("/api/v1/health").status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if self.process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"shapedna serve did not start: {self.log.read_text()[-2000:]}")
            time.sleep(0.1)

    def submit(self, files=None, *, store: bool = False, token: str | None = None, **fields) -> object:
        data = {**FORM, **{k: str(v) for k, v in fields.items()}}
        if store:
            data["store"] = "true"
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return self.client.post("/api/v1/jobs", data=data, files=files, headers=headers)

    def wait(self, job_id: str, timeout: float = 60, until=("done", "failed", "cancelled")) -> dict:
        deadline = time.monotonic() + timeout
        while True:
            job = self.client.get(f"/api/v1/jobs/{job_id}").json()
            if job["state"] in until or time.monotonic() > deadline:
                return job
            time.sleep(0.05)

    def worker_pids(self) -> list[int]:
        """The server's worker processes: its children (from /proc) that run the multiprocessing loop."""
        pids = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
                cmdline = (stat.parent / "cmdline").read_bytes()
            except OSError:
                continue
            if int(fields[1]) == self.process.pid and b"spawn_main" in cmdline:
                pids.append(int(stat.parent.name))
        return pids

    def rows(self) -> list:
        """The stored shapes, read from the store itself."""
        from shapedna.store import open_store

        with open_store(self.db, readonly=True) as db:
            return db.all()

    def stop(self, sig: int = signal.SIGTERM) -> None:
        self.client.close()
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


@pytest.fixture(scope="session")
def shapes(tmp_path_factory) -> dict[str, Path]:
    """The stored shapes' OFF files, and ``held-out``: a disguised copy of ``ellipsoid-b``."""
    folder = tmp_path_factory.mktemp("web-shapes")
    files = {name: write_off(folder / f"{name}.off", *vf) for name, vf in STORED.items()}
    files["held-out"] = write_off(folder / "held-out.off", *disguised(*STORED["ellipsoid-b"]))
    return files


@pytest.fixture(scope="session")
def seeded_store(shapes, tmp_path_factory) -> Path:
    from shapedna.cli.main import main

    db = tmp_path_factory.mktemp("web-store") / "store.sqlite"
    stored = [str(p) for name, p in shapes.items() if name != "held-out"]
    assert main(["db", "add", *stored, "--db", str(db), "-k", str(K), "--degree", "2"]) == 0
    return db


@pytest.fixture(scope="session")
def server(seeded_store, tmp_path_factory):
    """The service with a token: 2 workers, a queue of 4, uploads up to 1 MiB, jobs up to 60 s."""
    folder = tmp_path_factory.mktemp("web-server")
    token = folder / "token"
    token.write_text(secrets.token_hex(24) + "\n")
    srv = Server(
        seeded_store,
        folder / "state",
        token=token,
        args=("--jobs", "2", "--queue", "4", "--max-upload", "1", "--job-time-limit", "60"),
    )
    yield srv
    srv.stop()
