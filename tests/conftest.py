"""Shared fixtures: the project root and the shared real-mesh data."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("SHAPEDNA_DATA", ROOT.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_meshes() -> Path:
    folder = SHARED_DATA / "meshes"
    if not folder.is_dir():
        pytest.skip(f"shared mesh data not found at {folder} (set SHAPEDNA_DATA)")
    return folder
