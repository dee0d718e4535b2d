"""What a dataset store holds, grouped by scene and split: items complete of planned, how
pruning found their perturbations (attempts, rejections by reason) and what they cost."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from pipeline.store import DatasetStore
from schemas.run import SPLITS


@dataclass
class GroupSummary:
    """Items of one (scene, split): ``complete`` of ``planned``; ``attempts``: perturbations
    sampled for the complete ones (accepted + rejected); ``rejections``: by reason;
    ``ladder_s`` / ``reference_s``: render seconds of the halves and of the references."""

    scene: str
    split: str
    planned: int = 0
    complete: int = 0
    attempts: int = 0
    rejections: Counter[str] = field(default_factory=Counter)
    nonfinite: int = 0
    ladder_s: float = 0.0
    reference_s: float = 0.0

    @property
    def reference_share(self) -> float:
        total = self.ladder_s + self.reference_s
        return self.reference_s / total if total > 0 else 0.0

    def to_dict(self) -> dict:
        return {"scene": self.scene, "split": self.split, "planned": self.planned, "complete": self.complete,
                "attempts": self.attempts, "rejections": dict(self.rejections), "nonfinite": self.nonfinite,
                "ladder_s": round(self.ladder_s, 3), "reference_s": round(self.reference_s, 3),
                "reference_share": round(self.reference_share, 4)}


def summarize(store: DatasetStore) -> list[GroupSummary]:
    """One summary per (scene, split) the store plans or holds, in space order then split order."""
    groups: dict[tuple[str, str], GroupSummary] = {}

    def group(scene: str, split: str) -> GroupSummary:
        return groups.setdefault((scene, split), GroupSummary(scene, split))

    for space in store.attrs.get("spaces", []):
        for split in SPLITS:
            if space.get(f"{split}_count"):
                group(space["scene"], split).planned += int(space[f"{split}_count"])
    for i in store.complete_items():  # attributes checked: one item's bad metadata never breaks this
        a = store.item_attrs(i) or {}
        g = group(str(a.get("scene", "?")), str(a.get("split", "?")))
        g.complete += 1
        pruning = a.get("pruning") or {}
        g.attempts += int(pruning.get("attempts", 1))
        g.rejections.update(pruning.get("rejections") or {})
        g.nonfinite += sum((a.get("nonfinite") or {}).values())
        t = a.get("timings_s") or {}
        g.ladder_s += float(t.get("ladder", 0.0))
        g.reference_s += float(t.get("reference", 0.0))
    return list(groups.values())
