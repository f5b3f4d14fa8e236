"""Shared fixtures: the project root and the shared real-mesh data."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from shapedna.cli.main import build_parser

# The command line imports a subcommand's module when a command line names it; tests that patch a
# library function (``shapedna.compute.compute_spectrum``) and then run the command line need the
# modules imported first, with the real functions bound, as a separate process would have them.
build_parser()

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("SHAPEDNA_DATA", ROOT.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_meshes() -> Path:
    folder = SHARED_DATA / "meshes"
    if not folder.is_dir():
        pytest.skip(f"shared mesh data not found at {folder} (set SHAPEDNA_DATA)")
    return folder


@pytest.fixture(scope="module")
def pg_database():
    """A fresh PostgreSQL database on the test server for this module (dropped after it); its URL."""
    from tests.servers import fresh_database

    with fresh_database() as url:
        yield url


@pytest.fixture
def pg_url(pg_database):
    """The URL of an empty PostgreSQL store: a fresh schema in the module's database."""
    from tests.servers import fresh_schema, time_limit

    with time_limit(120):
        yield fresh_schema(pg_database)
