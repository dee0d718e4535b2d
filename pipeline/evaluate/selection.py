"""The model-size rule: per scene, the smallest model whose validation error is near the best."""
from __future__ import annotations

from collections import defaultdict

from schemas.report import ModelSelectionRow


def select_smallest(rows: list[ModelSelectionRow], tolerance: float) -> list[ModelSelectionRow]:
    """Copies of ``rows`` with ``chosen`` set on one row per scene: among that scene's models with
    ``val_relmse <= (1 + tolerance) * best``, the fewest FLOPs per megapixel (ties: fewer
    parameters, then name). Row order is kept."""
    if tolerance < 0:
        raise ValueError(f"tolerance must be >= 0, got {tolerance}")
    by_scene: dict[str, list[ModelSelectionRow]] = defaultdict(list)
    for r in rows:
        by_scene[r.scene].append(r)
    chosen = set()
    for scene, group in by_scene.items():
        best = min(r.val_relmse for r in group)
        near = [r for r in group if r.val_relmse <= (1.0 + tolerance) * best]
        pick = min(near, key=lambda r: (r.flops_per_mpx, r.params, r.model))
        chosen.add((scene, pick.model))
    return [r.model_copy(update={"chosen": (r.scene, r.model) in chosen}) for r in rows]
