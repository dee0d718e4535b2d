"""Render fingerprints follow the one compatibility policy (docs/dataset-format.md): a setting
added later (marked ``Since``) counts only away from its default, so older stores keep theirs."""
from pipeline.dataset.plan import _digest, render_fingerprint, training_fingerprint, training_records
from schemas.io import load
from schemas.render import RenderSettings, Since
from tests.conftest import REPO


def _marked(model=RenderSettings, prefix=""):
    """Dotted names of the ``Since``-marked fields of the render settings, at any depth."""
    for name, field in model.model_fields.items():
        inner = field.annotation if isinstance(field.annotation, type) else None
        if inner is not None and hasattr(inner, "model_fields"):
            yield from _marked(inner, f"{prefix}{name}.")
        elif any(isinstance(m, Since) for m in field.metadata):
            yield f"{prefix}{name}"


def test_a_later_setting_counts_only_away_from_its_default():
    assert list(_marked()) == ["reference.nfor_spp_factor", "reference.input_fraction",
                               "reference.validation_fraction", "reference.validation_max_spp"]
    cfg = load(REPO / "configs" / "quickstart.yaml").dataset
    before = cfg.render.model_dump(mode="json")
    for name in ("nfor_spp_factor", "validation_fraction", "validation_max_spp"):  # at their defaults: as
        del before["reference"][name]  # the settings of stores written before them recorded them
    assert render_fingerprint(cfg) == _digest(before)
    cfg.render.reference.nfor_spp_factor = 4
    assert render_fingerprint(cfg) != _digest(before)



def test_the_training_fingerprint_ignores_what_only_evaluation_references_and_test_items_see():
    cfg = load(REPO / "configs" / "library.yaml").dataset
    fp, records = training_fingerprint(cfg), training_records(cfg)
    changed = cfg.model_copy(deep=True)
    changed.render.reference.input_fraction, changed.render.reference.max_spp = 0.01, 4096
    changed.render.reference.validation_fraction, changed.render.reference.validation_max_spp = 0.05, 1024
    changed.spaces[0].test_count += 4
    assert training_fingerprint(changed) == fp and training_records(changed) == records
    assert render_fingerprint(changed) != render_fingerprint(cfg)  # a new store, the same training data
    changed.render.reference.nfor_spp_factor = 4
    assert training_fingerprint(changed) != fp
    traced = cfg.model_copy(deep=True)
    traced.render.reference.kind = "path_traced"  # then the traced settings make training references
    more = traced.model_copy(deep=True)
    more.render.reference.max_spp = 4096
    assert training_fingerprint(more) != training_fingerprint(traced)
