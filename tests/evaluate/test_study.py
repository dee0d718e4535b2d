"""Leave-one-scene-out and ablation studies on a real two-scene store, and the results page."""
import json

import pytest

from pipeline.dataset import build_dataset
from pipeline.evaluate.study import ablation, leave_one_out
from pipeline.flows.compose import run_study
from pipeline.report.keep import keep_result
from pipeline.report.results_page import write_results_page
from pipeline.store import DatasetStore
from schemas.io import load
from schemas.render import ReferenceSettings, RenderSettings
from schemas.run import DatasetConfig, PatchConfig, SpaceItems, TrainingConfig
from tests.conftest import REPO

TRAINING = TrainingConfig(kernel_size=3, blocks=1, channels=4, steps=4, batch_size=4, device="cpu")
PATCHES = PatchConfig(size=8, per_item=2)


@pytest.fixture(scope="module")
def two_scene_store(tmp_path_factory) -> str:
    render = RenderSettings(width=16, height=16, spp_ladder=[1, 2], max_depth=3, reference_spp=16,
                            reference=ReferenceSettings(kind="path_traced", rel_mse_threshold=None))
    spaces = [SpaceItems(space=load(REPO / "configs" / "perturbations" / f"{name}.yaml"), train_count=2,
                         validation_count=1, test_count=1) for name in ("living_room", "bathroom")]
    return build_dataset(str(tmp_path_factory.mktemp("study") / "d.zarr"), DatasetConfig(spaces=spaces, render=render))


def test_leave_one_out_never_trains_or_selects_on_the_scene_it_scores(two_scene_store, tmp_path):
    store = DatasetStore(two_scene_store)
    runs = leave_one_out(store, TRAINING, PATCHES)
    assert [(r.train_scenes, r.test_scenes) for r in runs] == [(("bathroom",), ("living_room",)),
                                                               (("living_room",), ("bathroom",))]
    results = run_study(two_scene_store, runs, str(tmp_path / "loso"))
    saved = json.loads((tmp_path / "loso" / "study.json").read_text())
    assert [r["test_scenes"] for r in saved] == [["living_room"], ["bathroom"]]
    assert set(saved[0]["relmse"]["living_room"]) == {"2", "4"} and saved[0]["steps"] == TRAINING.steps
    log = json.loads((tmp_path / "loso" / "loso-living_room" / "loss.json").read_text())
    val_items = {v for v in store.complete_items("validation") if store.item_attrs(v)["scene"] == "bathroom"}
    assert log["validations"] and len(val_items) == 1  # validated on bathroom's item only
    assert results[0].relmse["living_room"][4] > 0


def test_ablation_seeds_each_variant_and_the_page_reports_them(two_scene_store, tmp_path, store_report):
    store = DatasetStore(two_scene_store)
    runs = ablation(store, TRAINING, PATCHES, {"base": {}, "direct": {"reconstruction": "direct"},
                                                "patch-16": {"patches": {"size": 16}}}, seeds=2)
    assert [(r.variant, r.seed, r.training.seed) for r in runs][:2] == [("base", 0, 0), ("base", 1, 1)]
    assert runs[-1].patches.size == 16 and runs[2].training.reconstruction == "direct"
    run_study(two_scene_store, runs, str(tmp_path / "ablation"))
    kept = tmp_path / "kept"
    keep_result("library", store_report[1], kept)
    keep_result("ablation", tmp_path / "ablation" / "study.json", kept)
    page = write_results_page(tmp_path / "results.md", kept, notes="## What was tried\n\nkernel sizes 5 to 21")
    text = open(page).read()
    assert "### Targets" in text and "## Ablation" in text and "| direct |" in text and "| patch-16 |" in text
    assert "best OIDN (mode)" in text and "mcdp study results" in text and "docs/results/library.json" in text
    assert str(tmp_path) not in text and "/ OIDN [95%] call" in text
    assert text.rstrip().endswith("## What was tried\n\nkernel sizes 5 to 21")
