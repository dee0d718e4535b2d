"""The choice among trained models, per scene, on the rendered tiny store: every model scored on
the validation items (what the rule sees) with its measured time, the fastest within 5% of the
best chosen, shown in the report's page, JSON and headline."""
import json

from pipeline.evaluate.selection import CHOICE_TOLERANCE
from pipeline.report.summary import headline_markdown
from pipeline.score.method import scene_of
from pipeline.store import DatasetStore
from schemas.report import EvaluationReport
from schemas.run import EvaluationConfig, ModelSpec
from tests.conftest import REPO
from tests.evaluate.conftest import TINY_TRAINING


def test_the_fastest_model_near_the_best_on_validation_is_chosen_per_scene(tiny_store, tiny_store_patches,
                                                                           tmp_path):
    from pipeline.evaluate.stage import evaluate_store
    from pipeline.train.loop import train

    tiny = train(tiny_store_patches, TINY_TRAINING, str(tmp_path / "tiny"))
    shipped = str(REPO / "models" / "library-albedo-normal.pt")
    cfg = EvaluationConfig(methods=["noisy", "tiny", "library"], timing_size=None,
                           stability={"enabled": False},
                           models=[ModelSpec(name="tiny", path=tiny), ModelSpec(name="library", path=shipped)])
    html, path = evaluate_store(tiny_store, None, cfg, str(tmp_path / "report"))
    report = EvaluationReport.model_validate(json.loads(open(path).read()))
    store = DatasetStore(tiny_store)
    scenes = {scene_of(store.read_item(i)) for i in store.complete_items("validation")}
    rows = report.model_choice
    assert {r.scene for r in rows} == scenes and {r.model for r in rows} == {"tiny", "library"}
    assert report.choice_tolerance == CHOICE_TOLERANCE
    for scene in scenes:
        group = [r for r in rows if r.scene == scene]
        best = min(r.val_relmse for r in group)
        near = [r for r in group if r.val_relmse <= (1 + CHOICE_TOLERANCE) * best]
        (chosen,) = [r for r in group if r.chosen]
        assert chosen.s_per_mpx == min(r.s_per_mpx for r in near)
    for r in rows:  # the time is the report's own timing of that model
        assert r.s_per_mpx == report.timings[r.model].median > 0 and r.test_relmse > 0
    page = open(html).read()
    assert "Model per scene" in page and "the fastest trained model within 5%" in page
    assert "Model per scene (the fastest trained model within 5%" in headline_markdown(report)
