"""Scenes: built-in USD scenes, USD -> Mitsuba conversion and in-place perturbation.

The names below load their modules (usd-core, Mitsuba) on first use, so that importing a light
submodule (``errors``, ``reference``: what `mcdp validate` needs) stays fast."""
from __future__ import annotations

import importlib

_EXPORTS = {"apply_perturbation": "apply", "ConvertedScene": "converted", "SceneError": "errors",
            "load_scene": "loading", "load_space_scene": "loading", "build_scene": "mitsuba", "pin_scene": "mitsuba",
            "release_scene": "mitsuba", "scene_info": "mitsuba", "scene_slots": "mitsuba"}


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
