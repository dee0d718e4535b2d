"""The space's stage options reach the dataset: a variant selected in the space is the geometry
rendered into the store, and the item records how the stage was opened."""
from __future__ import annotations

import numpy as np
import yaml
from pxr import UsdGeom

from pipeline.dataset import build_dataset
from pipeline.store import DatasetStore
from schemas.io import load
from schemas.render import ReferenceSettings, RenderSettings
from schemas.run import DatasetConfig, SpaceItems
from tests.scenes.stage_builders import add_mesh, new_stage

RENDER = RenderSettings(width=16, height=16, spp_ladder=[1], max_depth=3, reference_spp=8,
                        reference=ReferenceSettings(kind="path_traced", rel_mse_threshold=None))


def write_scene(folder) -> None:
    """stage.usda: a floor (no lights) and /World/Prop with a 'shape' variant set: 'none'
    (default) or 'pillar' (a 1 m cube standing at the origin)."""
    stage = new_stage(path=str(folder / "stage.usda"))
    add_mesh(stage, "/World/Floor", [(-10, 0, -10), (-10, 0, 10), (10, 0, 10), (10, 0, -10)], [4], [0, 1, 2, 3])
    prop = UsdGeom.Xform.Define(stage, "/World/Prop").GetPrim()
    sets = prop.GetVariantSets().AddVariantSet("shape")
    sets.AddVariant("none")
    sets.AddVariant("pillar")
    sets.SetVariantSelection("pillar")
    with sets.GetVariantEditContext():
        cube = UsdGeom.Cube.Define(stage, "/World/Prop/Pillar")
        cube.AddTranslateOp().Set((0.0, 0.5, 0.0))
    sets.SetVariantSelection("none")
    stage.Save()


def test_variant_selected_in_the_space_is_rendered_into_the_store(tmp_path):
    write_scene(tmp_path)
    doc = {"kind": "perturbation_space", "scene": "stage.usda", "hotspots": [[0, 0.5, 0]],
           "camera_boxes": [{"min": [0, 1, 4], "max": [0, 1, 4]}], "fov_deg": {"min": 30, "max": 30},
           "pruning": {"hotspot_radius_m": None, "max_flat_fraction": None}}
    depths = {}
    for choice in ("none", "pillar"):
        variants = {"variants": {"/World/Prop": {"shape": choice}}} if choice == "pillar" else {}
        (tmp_path / f"{choice}.yaml").write_text(yaml.safe_dump({**doc, "stage": variants}))
        space = load(tmp_path / f"{choice}.yaml")
        cfg = DatasetConfig(spaces=[SpaceItems(space=space, train_count=1, validation_count=0, test_count=0)],
                            render=RENDER)
        store = DatasetStore(build_dataset(str(tmp_path / f"{choice}.zarr"), cfg))
        item = store.read_item(store.item_indices()[0])
        depths[choice] = float(np.median(item.buffers(2)["depth"][6:10, 6:10]))
        stage = item.attrs["stage"]
        assert stage["variants"]["/World/Prop"] == {"shape": choice} and stage["default_sky"] is True
    assert depths["pillar"] < 4.5 < 7.0 < depths["none"]  # the centre ray hits the pillar, else the floor
