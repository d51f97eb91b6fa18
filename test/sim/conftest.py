"""Fixtures of the closed-loop world tests (builders live in sim_helpers.py)."""

from __future__ import annotations

import pytest

from sim_helpers import instance, road


@pytest.fixture
def make_road():
    return road


@pytest.fixture
def make_instance():
    return instance
