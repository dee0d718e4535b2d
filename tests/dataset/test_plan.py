"""Render fingerprints: settings added later keep older stores' fingerprints at their defaults."""
from pipeline.dataset.plan import _digest, render_fingerprint
from schemas.io import load
from tests.conftest import REPO


def test_a_later_setting_counts_only_away_from_its_default():
    cfg = load(REPO / "configs" / "quickstart.yaml").dataset
    before = cfg.render.model_dump(mode="json")
    del before["reference"]["nfor_spp_factor"]  # the settings as stores written before it recorded them
    assert render_fingerprint(cfg) == _digest(before)
    cfg.render.reference.nfor_spp_factor = 4
    assert render_fingerprint(cfg) != _digest(before)
