"""Fixtures of the closed-loop world tests (builders live in support/sim_worlds.py)."""

from __future__ import annotations

import pytest

from support.sim_worlds import instance, road


@pytest.fixture
def make_road():
    return road


@pytest.fixture
def make_instance():
    return instance
