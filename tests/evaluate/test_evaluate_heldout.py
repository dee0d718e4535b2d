import pytest

from pipeline.evaluate.heldout_spaces import held_out_spaces, seen_scenes
from pipeline.paths import CONFIGS_DIR
from schemas.io import SpecError, load
from schemas.run import DatasetConfig, EvaluationConfig, SpaceItems
from schemas.spec import PerturbationSpace


def _dataset(*counts: tuple[str, int, int, int]) -> DatasetConfig:
    """A dataset of the shipped spaces: (scene, train, validation, test) each."""
    return DatasetConfig(spaces=[
        SpaceItems(space=load(CONFIGS_DIR / "perturbations" / f"{scene}.yaml", PerturbationSpace), train_count=t,
                   validation_count=v, test_count=n) for scene, t, v, n in counts])


def test_the_default_held_out_scene_is_the_reading_room():
    (held,) = held_out_spaces(EvaluationConfig(), _dataset(("living_room", 3, 1, 1)))
    assert held.space.scene == "reading_room" and "built-in scene reading_room" in held.description


def test_a_test_only_scene_of_the_dataset_is_the_held_out_scene():
    dataset = _dataset(("living_room", 3, 1, 1), ("reading_room", 0, 0, 2))
    assert seen_scenes(dataset) == {"living_room"}
    assert held_out_spaces(EvaluationConfig(), dataset) == []  # its test items are held out already
    with pytest.raises(SpecError, match="test items only, which are held-out items already"):
        held_out_spaces(EvaluationConfig(held_out_spaces=["configs/perturbations/reading_room.yaml"]), dataset)


def test_configured_spaces_are_checked_and_resolved(tmp_path, monkeypatch):
    dataset = _dataset(("living_room", 3, 1, 1), ("kitchen", 0, 1, 0))
    with pytest.raises(SpecError, match=r"held_out_spaces.0: 'nowhere.yaml' not found at .*nowhere.yaml"):
        held_out_spaces(EvaluationConfig(held_out_spaces=["nowhere.yaml"]), dataset)
    for scene in ("living_room", "kitchen"):  # trained, or validated on (selection sees it)
        with pytest.raises(SpecError, match=f"trains or validates on scene '{scene}'"):
            held_out_spaces(EvaluationConfig(held_out_spaces=[f"configs/perturbations/{scene}.yaml"]), dataset)
    monkeypatch.chdir(tmp_path)  # a relative path is the repository's, wherever the process runs
    (bathroom,) = held_out_spaces(EvaluationConfig(held_out_spaces=["configs/perturbations/bathroom.yaml"]), dataset)
    assert bathroom.space.scene == "bathroom" and str(CONFIGS_DIR / "perturbations") in bathroom.description
    mine = tmp_path / "bathroom.yaml"
    mine.write_text((CONFIGS_DIR / "perturbations" / "bathroom.yaml").read_text())
    (own,) = held_out_spaces(EvaluationConfig(held_out_spaces=[str(mine)]), dataset)
    assert str(mine) in own.description


def test_with_every_scene_trained_the_held_out_appearance_is_metal():
    scenes = [p.stem for p in sorted((CONFIGS_DIR / "perturbations").glob("*.yaml"))]
    (held,) = held_out_spaces(EvaluationConfig(), _dataset(*((s, 1, 0, 1) for s in scenes)))
    assert held.space.scene == scenes[0] and "metal" in held.description
    assert {m.choices[0].family for m in held.space.materials.values()} == {"metal"}


def test_the_stage_reports_a_test_only_scene_as_held_out(tmp_path):
    """A store with a trained scene and a test-only one: the second's items are held-out rows,
    outside ``all``, and give the stability suite its held-out case."""
    from pipeline.evaluate.stage import evaluate_store
    from pipeline.store import DatasetStore
    from schemas.report import EvaluationReport
    from tests.evaluate.conftest import synthetic_item

    dataset = _dataset(("living_room", 3, 1, 2), ("reading_room", 0, 0, 1))
    store = DatasetStore.create(str(tmp_path / "dataset.zarr"), {
        "fingerprint": "test", "render": dataset.render.model_dump(mode="json"), "variant": "synthetic",
        "dataset": dataset.model_dump(mode="json")})
    for it in [synthetic_item(4, "living_room", [1, 2, 4]), synthetic_item(5, "living_room", [1, 2, 4]),
               synthetic_item(9, "reading_room", [1, 2, 4])]:
        store.write_item(it.index, it.halves, it.reference, {**it.attrs, "ladder": it.ladder})
    cfg = EvaluationConfig(methods=["noisy", "gaussian"], timing_size=32)
    _, json_path = evaluate_store(store.path, None, cfg, str(tmp_path / "report"))
    report = EvaluationReport.model_validate_json(open(json_path).read())
    assert [(i.index, i.held_out) for i in report.items] == [(4, False), (5, False), (9, True)]
    assert {(r.scene, r.held_out) for r in report.results} == {("living_room", False), ("reading_room", True)}
    assert report.stress_cases[-1].name == "held_out_scene" and "reading_room" in report.stress_cases[-1].description
    assert not report.notes
