"""Shared fixtures: the built-in living room (the scene cache is tests/conftest.py's)."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def living_room():
    from pipeline.scenes import load_scene

    return load_scene("living_room")
