"""The selection rules: per scene, the cheapest model whose validation error is near the best
(cheapest by FLOPs for the learning-speed study's sizes, by measured time among trained models)."""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence
from typing import TypeVar

from schemas.report import ModelChoiceRow, ModelSelectionRow

Row = TypeVar("Row", ModelSelectionRow, ModelChoiceRow)
#: "Model no more than a scene needs": the trained model chosen per scene is the fastest within
#: this fraction of the scene's best validation relMSE.
CHOICE_TOLERANCE = 0.05


def choose(rows: Sequence[Row], tolerance: float, cost: Callable[[Row], tuple]) -> list[Row]:
    """Copies of ``rows`` with ``chosen`` set on one row per scene: among that scene's rows with
    ``val_relmse <= (1 + tolerance) * best``, the one of least ``cost``. Row order is kept."""
    if tolerance < 0:
        raise ValueError(f"tolerance must be >= 0, got {tolerance}")
    by_scene: dict[str, list[Row]] = defaultdict(list)
    for r in rows:
        by_scene[r.scene].append(r)
    chosen = set()
    for scene, group in by_scene.items():
        best = min(r.val_relmse for r in group)
        pick = min((r for r in group if r.val_relmse <= (1.0 + tolerance) * best), key=cost)
        chosen.add((scene, pick.model))
    return [r.model_copy(update={"chosen": (r.scene, r.model) in chosen}) for r in rows]


def select_smallest(rows: list[ModelSelectionRow], tolerance: float) -> list[ModelSelectionRow]:
    """``choose`` by FLOPs per megapixel (ties: fewer parameters, then name)."""
    return choose(rows, tolerance, lambda r: (r.flops_per_mpx, r.params, r.model))


def select_fastest(rows: list[ModelChoiceRow], tolerance: float = CHOICE_TOLERANCE) -> list[ModelChoiceRow]:
    """``choose`` by measured seconds per megapixel (ties: name)."""
    return choose(rows, tolerance, lambda r: (r.s_per_mpx, r.model))
