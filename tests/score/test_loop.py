"""One scoring loop: training validation, the evaluation, the model-size sweep and the studies
score the same model on the same items to the same numbers (on the real ``tiny_store``), and no
module outside ``pipeline/score`` measures items itself."""
import ast

import numpy as np
import pytest

from pipeline.evaluate.run import evaluate
from pipeline.evaluate.study import study_scores
from pipeline.evaluate.sweep import scene_relmse
from pipeline.score.loop import score
from pipeline.score.method import Method
from pipeline.score.metrics import METRICS, relmse
from pipeline.store import DatasetStore
from pipeline.train.checkpoint import load_denoiser
from pipeline.train.shipped import shipped_model
from pipeline.train.validate import validate
from schemas.report import ALL_SCENES
from tests.conftest import REPO

pytestmark = pytest.mark.pipeline_data

#: Modules outside pipeline/score that may call a per-image metric, and why (none loops over items).
METRIC_CALLERS = {
    "pipeline/evaluate/stability.py": "one stress case's verdict",
    "pipeline/report/page.py": "the relMSE printed under a crop",
}


def test_every_scorer_gives_the_same_numbers_for_the_same_model_and_items(tiny_store):
    store = DatasetStore(tiny_store)
    items = [store.read_item(i) for i in store.complete_items("test")]
    path = str(shipped_model("full"))
    model = load_denoiser(path)
    method = Method("library-full", model.denoise)
    (scene,) = {it.attrs["scene"] for it in items}

    validated = validate(model, items)
    per_item, _ = evaluate(items, [method])
    assert validated == {m: float(np.mean([getattr(r, m) for r in per_item])) for m in ("relmse", "mape", "ssim")}
    assert scene_relmse(method, items, 0.0) == {scene: validated["relmse"]}
    studied = study_scores(path, store, (scene,), 0.0, ("relmse", "ssim"))
    for metric in ("relmse", "ssim"):
        by_spp = studied[metric][scene]
        assert sorted(by_spp) == items[0].total_spps
        assert float(np.mean(list(by_spp.values()))) == pytest.approx(validated[metric], rel=1e-12)
    first = per_item[0]
    out = model.denoise(items[0].buffers(first.spp))
    assert first.relmse == relmse(out, items[0].reference) < relmse(items[0].buffers(first.spp)["color"],
                                                                    items[0].reference)


def test_rows_are_per_item_spp_and_method_and_pool_over_scenes(tiny_store):
    store = DatasetStore(tiny_store)
    items = [store.read_item(i) for i in (*store.complete_items("validation"), *store.complete_items("test"))]
    half = Method("half", lambda b: 0.5 * b["color"])
    seen = []
    rows = score([half, Method("same", lambda b: b["color"])], items, metrics=("relmse",),
                 observe=lambda item, spp, outputs: seen.append((item.index, spp, list(outputs))))
    assert [(r.item, r.spp, r.method) for r in rows] == [(it.index, spp, m) for it in items for spp in it.total_spps
                                                        for m in ("half", "same")]
    assert seen == [(it.index, spp, ["half", "same"]) for it in items for spp in it.total_spps]
    with pytest.raises(ValueError, match="unique"):
        score([half, half], items)
    assert set(scene_relmse(half, items, 0.0)) == {"living_room"}  # one scene: nothing to pool into ALL_SCENES
    relabelled = [*items[:1], type(items[1])(items[1].index, items[1].ladder, items[1].halves, items[1].reference,
                                             {**items[1].attrs, "scene": "other"})]
    assert set(scene_relmse(half, relabelled, 0.0)) == {"living_room", "other", ALL_SCENES}


def _metric_calls(path) -> list[str]:
    """Names of ``pipeline.score.metrics`` metrics the module at ``path`` imports."""
    imports = [node for node in ast.walk(ast.parse(path.read_text()))
               if isinstance(node, ast.ImportFrom) and node.module == "pipeline.score.metrics"]
    return [a.name for node in imports for a in node.names if a.name in {*METRICS, "measure"}]


def test_no_module_outside_score_measures_items_itself():
    """A second scoring loop would import the metrics; only the listed single-image uses do."""
    modules = [*(REPO / "pipeline").rglob("*.py"), *(REPO / "services").rglob("*.py")]
    found = {str(p.relative_to(REPO)): calls for p in sorted(modules)
             if p.parent.name != "score" and (calls := _metric_calls(p))}
    assert set(found) == set(METRIC_CALLERS), f"score items with pipeline.score.loop.score, not by hand: {found}"
