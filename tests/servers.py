"""Real servers for the tests: the system PostgreSQL, a throwaway PostgreSQL cluster, a Dask LocalCluster.

Without a server the tests that need it are skipped with the reason — unless
``SHAPEDNA_REQUIRE_SERVERS=1`` (set by ``.ci/run``), which turns those skips into
failures.  The PostgreSQL to use is ``SHAPEDNA_TEST_POSTGRES`` (a URL of a role
that may create databases), by default the role and database ``.ci/run`` creates.
"""

from __future__ import annotations

import contextlib
import faulthandler
import glob
import logging
import os
import shutil
import socket
import subprocess
import tempfile
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import quote, urlsplit, urlunsplit

import pytest

REQUIRED = os.environ.get("SHAPEDNA_REQUIRE_SERVERS") == "1"
ADMIN_URL = os.environ.get(
    "SHAPEDNA_TEST_POSTGRES", "postgresql://shapedna_test:shapedna-test@127.0.0.1:5432/shapedna_test"
)
SRC = str(Path(__file__).resolve().parents[1] / "src")


def unavailable(reason: str) -> None:
    """Skip for want of a server — or fail, when the servers are required (``SHAPEDNA_REQUIRE_SERVERS=1``)."""
    if REQUIRED:
        pytest.fail(f"{reason} (SHAPEDNA_REQUIRE_SERVERS=1: a server is required)", pytrace=False)
    pytest.skip(reason)


def with_database(url: str, database: str, *, options: str | None = None) -> str:
    """``url`` pointing at ``database`` (and with libpq ``options``, e.g. a search path)."""
    parts = urlsplit(url)
    query = f"options={quote(options)}" if options else ""
    return urlunsplit((parts.scheme, parts.netloc, "/" + database, query, ""))


def admin_connection(url: str = ADMIN_URL):
    try:
        import psycopg
    except ImportError:
        unavailable("psycopg is not installed (extra 'postgres')")
    try:
        return psycopg.connect(url, autocommit=True, connect_timeout=5)
    except psycopg.Error as err:
        unavailable(f"no PostgreSQL server for the tests at {ADMIN_URL.split('@')[-1]}: {' '.join(str(err).split())}")
    raise AssertionError("unreachable")


@contextlib.contextmanager
def fresh_database() -> Iterator[str]:
    """A new database on the test server (dropped afterwards); yields its URL."""
    name = f"shapedna_t_{uuid.uuid4().hex[:10]}"
    with admin_connection() as con:
        con.execute(f'CREATE DATABASE "{name}"')
    try:
        yield with_database(ADMIN_URL, name)
    finally:
        _drop_database(name)


def _drop_database(name: str, tries: int = 20) -> None:
    """``DROP DATABASE … WITH (FORCE)``, again after a moment while a process the test role may not end holds it.

    An autovacuum worker (a superuser's process) can be working in the new database right then: FORCE
    may not terminate it, and it ends by itself within a second.
    """
    import psycopg

    for attempt in range(tries):
        try:
            with admin_connection() as con:
                con.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
            return
        except (psycopg.errors.InsufficientPrivilege, psycopg.errors.ObjectInUse):
            if attempt == tries - 1:
                raise
            time.sleep(0.5)


def fresh_schema(database_url: str) -> str:
    """A new schema in the database ``database_url``; the URL of a store in it (dropped with the database)."""
    import psycopg

    name = f"s_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(database_url, autocommit=True) as con:
        con.execute(f'CREATE SCHEMA "{name}"')
    return with_database(database_url, urlsplit(database_url).path.lstrip("/"), options=f"-csearch_path={name}")


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Dump every thread's traceback and end the run if a test hangs (an unclosed cluster, a lost server)."""
    faulthandler.dump_traceback_later(seconds, exit=True)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


@contextlib.contextmanager
def local_cluster(n_workers: int = 2) -> Iterator[object]:
    """A Dask ``LocalCluster`` of ``n_workers`` one-thread worker processes, always closed."""
    try:
        import dask
        import distributed
    except ImportError:
        unavailable("dask.distributed is not installed (extra 'cluster')")
    with dask.config.set({"distributed.scheduler.allowed-failures": 3}):
        cluster = distributed.LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            scheduler_kwargs={"dashboard": False},
            dashboard_address=":0",
            env={"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"},
            silence_logs=logging.ERROR,
        )
    try:
        yield cluster
    finally:
        cluster.close(timeout=30)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class PrivatePostgres:
    """A throwaway PostgreSQL cluster (``initdb`` in a temporary folder, its own port), never the system one."""

    def __init__(self) -> None:
        found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb")) or [shutil.which("initdb") or ""]
        if not found[-1]:
            unavailable("no initdb to make a throwaway PostgreSQL cluster")
        self.bin = Path(found[-1]).parent
        self.folder = Path(tempfile.mkdtemp(prefix="shapedna-pg-"))
        self.folder.chmod(0o755)
        self.data = self.folder / "data"
        self.port = _free_port()
        self.user = None
        if os.geteuid() == 0:  # initdb refuses root: run the server as the postgres user
            self.user = "postgres"
            shutil.chown(self.folder, "postgres")
        self._run("initdb", "-D", str(self.data), "-U", "postgres", "--auth=trust", "-N")
        self.url = f"postgresql://postgres@127.0.0.1:{self.port}/postgres"

    def _run(self, tool: str, *args: str) -> None:
        command = [str(self.bin / tool), *args]
        if self.user:
            command = ["runuser", "-u", self.user, "--", *command]
        subprocess.run(command, check=True, capture_output=True, cwd=self.folder, timeout=120)

    def _ctl(self, *args: str) -> None:
        options = f"-p {self.port} -k {self.folder} -c listen_addresses=127.0.0.1 -c fsync=off"
        self._run("pg_ctl", "-D", str(self.data), "-o", options, "-l", str(self.folder / "log"), "-w", *args)

    def start(self) -> None:
        self._ctl("start")

    def stop(self) -> None:
        self._ctl("stop", "-m", "fast")

    def close(self) -> None:
        with contextlib.suppress(subprocess.SubprocessError, OSError):
            self._ctl("stop", "-m", "immediate")
        shutil.rmtree(self.folder, ignore_errors=True)


def wait_until(condition, timeout: float, step: float = 0.05) -> bool:
    """Poll ``condition()`` until it is true or ``timeout`` seconds pass; whether it became true."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(step)
    return bool(condition())


def subprocess_env() -> dict[str, str]:
    """The environment of a ``python -m shapedna`` child: this checkout's sources first."""
    return {**os.environ, "PYTHONPATH": SRC}
