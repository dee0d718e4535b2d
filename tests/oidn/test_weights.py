"""OIDN's networks found in the installed library: every name identified once, shapes as named,
the identification cached."""
import json

import numpy as np
import pytest

from pipeline.oidn import weights
from pipeline.oidn.network import size_of
from pipeline.oidn.weights import NETWORKS, core_library, find_blobs, stock_blob, stock_weights

#: Parameter counts of OIDN's U-Nets per size (3 to 9 inputs).
PARAMETERS = {"small": (316_000, 322_000), "default": (914_000, 921_000), "large": (3_840_000, 3_850_000)}


def test_every_network_oidn_ships_is_named_with_its_shape():
    assert len(NETWORKS) == 21 and {"rt_hdr_alb_nrm_small", "rt_hdr_calb_cnrm_large", "rt_nrm_large"} <= set(NETWORKS)
    blobs = {name: stock_blob(name) for name in NETWORKS}
    assert len(set(blobs.values())) == len(blobs)  # each name its own blob
    for name, spec in NETWORKS.items():
        tensors = stock_weights(name)
        assert size_of(tensors) == (spec.in_channels, spec.size), name
        lo, hi = PARAMETERS[spec.size]
        assert lo <= sum(t.size for t in tensors.values()) <= hi, name
    assert len(find_blobs(core_library().read_bytes())) >= len(NETWORKS)  # + RTLightmap's


def test_identification_is_cached_and_read_back_without_running_oidn(oidn_cache, monkeypatch):
    before = stock_blob("rt_hdr")
    files = list(__import__("pathlib").Path(oidn_cache).glob("networks-*.json"))
    assert len(files) == 1 and set(json.loads(files[0].read_text())["networks"]) == set(NETWORKS)
    weights._library.cache_clear()

    def no_oidn(*args, **kwargs):
        raise AssertionError("identification ran again")

    monkeypatch.setattr(weights, "run_filter", no_oidn)
    assert stock_blob("rt_hdr") == before


def test_unknown_network_names_the_choices():
    with pytest.raises(KeyError, match="rt_hdr_alb_nrm"):
        stock_weights("rt_hdr_albedo")


def test_probe_images_are_fixed():
    a, b = weights.probe_images(), weights.probe_images()
    assert all(np.array_equal(a[k], b[k]) for k in a)
