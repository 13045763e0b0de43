"""Fixtures of the workspace integration tests (helpers live in bagfixtures.py)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from bagfixtures import make_bag

# DDS tests run on the domains 11..19 with localhost-only discovery.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture
def small_bag(tmp_path: Path) -> Path:
    return make_bag(tmp_path / "input", n=20)
