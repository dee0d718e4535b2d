"""Errors raised while loading, converting or perturbing a scene."""
from __future__ import annotations


class SceneError(ValueError):
    """A scene reference, asset path, scene content or perturbation that cannot be used."""
