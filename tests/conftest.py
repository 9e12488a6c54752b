"""Shared test fixtures: paths to the real data in ../shared/data/external."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

REPO = Path(__file__).resolve().parents[1]
EXTERNAL = Path(os.environ.get("TOONFACE_EXTERNAL", REPO.parent / "shared" / "data" / "external"))


@pytest.fixture(scope="session")
def external() -> Path:
    """The shared real-data folder; tests that need it skip if it is absent."""
    if not EXTERNAL.is_dir():
        pytest.skip(f"real data folder {EXTERNAL} not present")
    return EXTERNAL


# CI runs the fuzz tests derandomized, so a run is reproducible; sessions explore new inputs.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
