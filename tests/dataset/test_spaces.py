"""Multi-scene datasets on real renders: global item indices, three disjoint splits, appending a
space renders only the new items, pruning runs in the render path."""
import json

import numpy as np
import pytest
import zarr

from pipeline.dataset import build, build_dataset, plan_items
from pipeline.dataset.summary import summarize
from pipeline.store import DatasetStore, StoreError
from schemas.io import load
from schemas.render import ReferenceSettings, RenderSettings
from schemas.run import DatasetConfig, SpaceItems
from tests.conftest import REPO

RENDER = RenderSettings(width=16, height=16, spp_ladder=[1, 2], max_depth=4, reference_spp=16,
                        reference=ReferenceSettings(kind="path_traced", rel_mse_threshold=None))


def _space(name: str, **update):
    space = load(REPO / "configs" / "perturbations" / f"{name}.yaml")
    return space.model_copy(update=update)


def _dataset(*entries: SpaceItems) -> DatasetConfig:
    return DatasetConfig(spaces=list(entries), render=RENDER)


def _arrays(path: str, index: int) -> dict[str, bytes]:
    g = zarr.open_group(path, path=f"items/{index:06d}", mode="r")
    return {name: g[name][...].tobytes() for name in ("A", "B", "reference")}


@pytest.fixture
def render_calls(monkeypatch) -> list:
    """Every ladder render of the dataset stage, counted."""
    calls: list = []
    real = build.render_ladder

    def counting(*args, **kw):
        calls.append(args)
        return real(*args, **kw)

    monkeypatch.setattr(build, "render_ladder", counting)
    return calls


def test_items_are_numbered_space_by_space_and_split_by_split():
    a = SpaceItems(space=_space("living_room"), train_count=2, validation_count=1, test_count=1)
    b = SpaceItems(space=_space("bathroom"), train_count=1, validation_count=0, test_count=2)
    items = plan_items(_dataset(a, b))
    assert [(i.index, i.split, i.space, i.local) for i in items] == [
        (0, "train", 0, 0), (1, "train", 0, 1), (2, "validation", 0, 2), (3, "test", 0, 3),
        (4, "train", 1, 0), (5, "test", 1, 1), (6, "test", 1, 2)]
    by_split = {s: {i.index for i in items if i.split == s} for s in ("train", "validation", "test")}
    assert sum(map(len, by_split.values())) == len(items)  # disjoint and complete
    shorthand = DatasetConfig.model_validate({"space": _space("living_room").model_dump(), "train_count": 2,
                                              "validation_count": 1, "test_count": 1, "render": RENDER.model_dump()})
    assert plan_items(shorthand) == items[:4]


def test_appending_a_space_renders_only_its_items(tmp_path, render_calls):
    living = SpaceItems(space=_space("living_room"), train_count=1, validation_count=0, test_count=1)
    path = build_dataset(str(tmp_path / "d.zarr"), _dataset(living))
    assert len(render_calls) == 2
    first = {i: _arrays(path, i) for i in (0, 1)}
    bathroom = SpaceItems(space=_space("bathroom"), train_count=1, validation_count=1, test_count=0)
    build_dataset(path, _dataset(living, bathroom))
    assert len(render_calls) == 4  # the two new items only
    store = DatasetStore(path)
    assert {i: _arrays(path, i) for i in (0, 1)} == first
    scenes = {i: (store.item_attrs(i)["scene"], store.item_attrs(i)["split"]) for i in store.complete_items()}
    assert scenes == {0: ("living_room", "train"), 1: ("living_room", "test"), 2: ("bathroom", "train"),
                      3: ("bathroom", "validation")}
    assert store.complete_items("test") == [1] and store.complete_items("validation") == [3]
    groups = {(g.scene, g.split): (g.complete, g.planned) for g in summarize(store)}
    assert groups == {("living_room", "train"): (1, 1), ("living_room", "test"): (1, 1),
                      ("bathroom", "train"): (1, 1), ("bathroom", "validation"): (1, 1)}
    assert store.attrs["scenes"] == ["bathroom", "living_room"]
    from pipeline.patches.extract import extract_patches
    from schemas.run import PatchConfig

    stats = extract_patches((store.read_item(i) for i in store.complete_items()), PatchConfig(size=8, per_item=2),
                            str(tmp_path / "p.zarr"))
    assert stats["scenes"] == {"living_room": 4, "bathroom": 4}  # 2 per rung x 2 rungs, from both scenes
    # an item's content depends on its own space only: bathroom's first item equals a bathroom-only store's
    alone = build_dataset(str(tmp_path / "alone.zarr"), _dataset(bathroom))
    assert _arrays(alone, 0) == _arrays(path, 2)


def test_a_changed_space_is_refused_not_overwritten(tmp_path):
    living = SpaceItems(space=_space("living_room"), train_count=1, validation_count=0, test_count=0)
    path = build_dataset(str(tmp_path / "d.zarr"), _dataset(living))
    before = _arrays(path, 0)
    changed = living.model_copy(update={"space": _space("living_room", seed=99)})
    with pytest.raises(StoreError, match=r"dataset.spaces.0 .*appending spaces"):
        build_dataset(path, _dataset(changed))
    with pytest.raises(StoreError, match="only grows by appending"):
        build_dataset(path, _dataset(living.model_copy(update={"train_count": 2})))
    assert _arrays(path, 0) == before


def test_pruned_perturbations_never_reach_the_store(tmp_path):
    inside = {"min": [-1.8, 1.0, 0.4], "max": [1.8, 2.0, 2.2], "weight": 1.0}
    outside = {"min": [6.0, 1.0, 6.0], "max": [7.0, 2.0, 7.0], "weight": 9.0}  # behind the room's walls
    space = _space("living_room").model_validate({**_space("living_room").model_dump(),
                                                  "camera_boxes": [inside, outside]})
    path = build_dataset(str(tmp_path / "pruned.zarr"),
                         _dataset(SpaceItems(space=space, train_count=3, validation_count=0, test_count=1)))
    store = DatasetStore(path)
    rejected = 0
    for i in store.complete_items():
        attrs = store.item_attrs(i)
        origin = np.array(attrs["perturbation"]["camera"]["origin"])
        assert (origin >= inside["min"]).all() and (origin <= inside["max"]).all()
        pruning = attrs["pruning"]
        assert pruning["attempts"] == 1 + sum(pruning["rejections"].values())
        rejected += sum(pruning["rejections"].values())
    assert rejected >= 3
    (train,) = (g for g in summarize(store) if g.split == "train")
    assert sum(train.rejections.values()) >= 1 and set(train.rejections) <= {"inside_geometry", "too_close",
                                                                          "hotspot_occluded"}
    assert json.loads(json.dumps(train.to_dict()))["attempts"] == train.complete + sum(train.rejections.values())
