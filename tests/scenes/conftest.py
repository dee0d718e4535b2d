"""Shared fixtures: a per-session scene cache and the Mitsuba variant."""
from __future__ import annotations

import os

import pytest

from pipeline.render.variant import select_variant


@pytest.fixture(scope="session", autouse=True)
def scene_cache(tmp_path_factory):
    """Author built-in scenes into a temporary cache (never the user's)."""
    old = os.environ.get("MCDP_SCENE_CACHE")
    os.environ["MCDP_SCENE_CACHE"] = str(tmp_path_factory.mktemp("scene_cache"))
    select_variant()
    yield os.environ["MCDP_SCENE_CACHE"]
    if old is None:
        os.environ.pop("MCDP_SCENE_CACHE")
    else:
        os.environ["MCDP_SCENE_CACHE"] = old


@pytest.fixture(scope="session")
def living_room():
    from pipeline.scenes import load_scene

    return load_scene("living_room")
