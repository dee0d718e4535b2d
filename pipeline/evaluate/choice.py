"""The choice among trained models, per scene: each of the report's models scored on the
validation items (what ``selection.select_fastest`` sees) and on the test items (reported only),
with its measured time."""
from __future__ import annotations

from pipeline.evaluate.sweep import scene_relmse
from pipeline.score.method import Method
from pipeline.store.item import Item
from schemas.report import MethodTiming, ModelChoiceRow


def score_models(methods: list[Method], validation: list[Item], test: list[Item], timings: dict[str, MethodTiming],
                 trim: float = 0.0) -> list[ModelChoiceRow]:
    """One unselected row per (scene, model) of ``methods`` (trained models, two or more) with
    validation items of the scene: validation and test relMSE, median seconds per megapixel."""
    rows = []
    for method in methods:
        tested = scene_relmse(method, test, trim)
        for scene, err in scene_relmse(method, validation, trim).items():
            rows.append(ModelChoiceRow(scene=scene, model=method.name, val_relmse=err,
                                       s_per_mpx=timings[method.name].median, test_relmse=tested.get(scene)))
    return rows
