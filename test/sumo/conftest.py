"""SUMO tests: networks are generated into a per-session cache folder."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterator

import pytest


@pytest.fixture(scope="session", autouse=True)
def sumo_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Generate the networks of this test session into a fresh folder ($CORMCTS_SUMO_CACHE)."""
    path = tmp_path_factory.mktemp("sumo_cache")
    old = os.environ.get("CORMCTS_SUMO_CACHE")
    os.environ["CORMCTS_SUMO_CACHE"] = str(path)
    try:
        yield path
    finally:
        if old is None:
            os.environ.pop("CORMCTS_SUMO_CACHE", None)
        else:
            os.environ["CORMCTS_SUMO_CACHE"] = old
