"""Scenes: built-in USD scenes, USD -> Mitsuba conversion and in-place perturbation."""
from pipeline.scenes.apply import apply_perturbation
from pipeline.scenes.converted import ConvertedScene
from pipeline.scenes.errors import SceneError
from pipeline.scenes.loading import load_scene, load_space_scene
from pipeline.scenes.mitsuba import build_scene, pin_scene, release_scene, scene_info, scene_slots

__all__ = ["ConvertedScene", "SceneError", "apply_perturbation", "build_scene", "load_scene", "load_space_scene",
           "pin_scene", "release_scene", "scene_info", "scene_slots"]
