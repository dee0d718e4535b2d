"""Studies on a multi-scene dataset: models trained on chosen scenes with chosen settings, each
scored on the test items of chosen scenes (relMSE per scene and total spp, trimmed as the
reports are).

A study is a list of ``StudyRun`` (a name, a training config, the scenes it trains on, the
scenes it is scored on, the patch settings); ``pipeline.flows.compose.run_study`` makes its
patches and models and scores them here (``study_scores``). ``leave_one_out`` and ``ablation``
build the two studies the results page reports.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from pipeline.score.aggregate import means
from pipeline.score.loop import score
from pipeline.score.method import Method
from pipeline.store import DatasetStore
from pipeline.train.checkpoint import load_denoiser
from schemas.run import PatchConfig, TrainingConfig


@dataclass(frozen=True)
class StudyRun:
    """One model of a study: trained with ``training`` on the train items of ``train_scenes``
    (patches by ``patches``), scored on the test items of ``test_scenes``."""

    name: str
    training: TrainingConfig
    train_scenes: tuple[str, ...]
    test_scenes: tuple[str, ...]
    patches: PatchConfig
    group: str = ""
    variant: str = ""
    seed: int = 0


@dataclass
class StudyResult:
    """A run's scores: metric -> scene -> total spp -> mean over the scene's test items."""

    run: StudyRun
    scores: dict[str, dict[str, dict[int, float]]] = field(default_factory=dict)
    train_s: float = 0.0
    steps: int = 0

    @property
    def relmse(self) -> dict[str, dict[int, float]]:
        return self.scores["relmse"]

    def to_dict(self) -> dict:
        r = self.run
        return {"name": r.name, "group": r.group, "variant": r.variant, "seed": r.seed, "steps": self.steps,
                "train_scenes": list(r.train_scenes), "test_scenes": list(r.test_scenes), "train_s": self.train_s,
                "training": r.training.model_dump(mode="json"), "patches": r.patches.model_dump(mode="json"),
                **{metric: {s: {str(k): v for k, v in by.items()} for s, by in per.items()}
                   for metric, per in self.scores.items()}}


def items_by_scene(store: DatasetStore, split: str, scenes: Sequence[str]) -> list[int]:
    """Indices of the complete ``split`` items of ``scenes``, in store order."""
    wanted = set(scenes)
    return [i for i in store.complete_items(split) if store.item_attrs(i).get("scene") in wanted]


def study_scores(model: str, store: DatasetStore, scenes: Sequence[str], trim: float,
                 metrics: Sequence[str] = ("relmse",)) -> dict[str, dict[str, dict[int, float]]]:
    """Metric -> scene -> total spp -> mean (trimmed by ``trim``) of ``model`` over the test
    items of each of ``scenes``."""
    items = (store.read_item(i) for i in items_by_scene(store, "test", scenes))
    rows = score([Method("model", load_denoiser(model).denoise)], items, metrics=metrics, trim=trim)
    out: dict[str, dict[str, dict[int, float]]] = {m: {scene: {} for scene in scenes} for m in metrics}
    for metric in metrics:
        for (scene, spp), value in means(rows, metric, lambda r: (r.scene, r.spp)).items():
            out[metric][scene][spp] = value
    return out


def trained_scenes(store: DatasetStore) -> tuple[str, ...]:
    """Scenes with train items, in dataset order."""
    return tuple(s["scene"] for s in store.attrs.get("spaces", []) if s.get("train_count"))


def leave_one_out(store: DatasetStore, training: TrainingConfig, patches: PatchConfig) -> list[StudyRun]:
    """One run per trained scene: trained on every other trained scene, scored on it."""
    scenes = trained_scenes(store)
    return [StudyRun(f"loso-{s}", training, tuple(x for x in scenes if x != s), (s,), patches, group="loso",
                     variant=s) for s in scenes]


def ablation(store: DatasetStore, training: TrainingConfig, patches: PatchConfig,
             variants: dict[str, dict], seeds: int = 2) -> list[StudyRun]:
    """Every variant (name -> changes to ``training``, or ``{"patches": {...}}`` changes to the
    patch settings) with ``seeds`` training seeds, trained on every trained scene and scored on
    their test items."""
    scenes = trained_scenes(store)
    runs = []
    for name, change in variants.items():
        change = dict(change)
        patch_cfg = patches.model_copy(update=change.pop("patches", {}))
        for seed in range(seeds):
            cfg = training.model_copy(update={**change, "seed": training.seed + seed})
            runs.append(StudyRun(f"ablation-{name}-s{seed}", TrainingConfig.model_validate(cfg.model_dump()), scenes,
                                 scenes, patch_cfg, group="ablation", variant=name, seed=seed))
    return runs
