"""The colour + albedo + normal feature set: reads only those buffers, trains, and denoises
renders that have nothing else."""
import numpy as np
import pytest

from pipeline.train.checkpoint import load_denoiser
from pipeline.train.model import DenoisingNet
from pipeline.train.preprocess import feature_layout, features, input_buffers
from pipeline.train.shipped import feature_set_for
from tests.train.helpers import random_buffers


def test_the_albedo_normal_set_reads_colour_albedo_and_normal_only(tiny_cfg):
    cfg = tiny_cfg.model_copy(update={"feature_set": "albedo_normal"})
    assert input_buffers("albedo_normal") == ("color", "albedo", "normal")
    assert feature_layout("log", "albedo_normal") == {"log_color": 3, "albedo": 3, "normal": 3}
    b = random_buffers(1, 16, 16)
    assert features(b, "log", "albedo_normal").shape == (1, 9, 16, 16)
    net = DenoisingNet(cfg)
    only = {k: b[k] for k in ("color", "albedo", "normal")}
    assert net(only).shape == (1, 3, 16, 16)  # no variance, depth or visibility needed


def test_an_albedo_normal_model_denoises_a_plain_render(trained_albedo_normal, held_out):
    denoiser = load_denoiser(trained_albedo_normal)
    assert denoiser.cfg.feature_set == "albedo_normal"
    item = held_out[0]
    buffers = {k: v for k, v in item.buffers(4).items() if k in ("color", "albedo", "normal")}
    out = denoiser.denoise(buffers)
    assert out.shape == (32, 40, 3) and np.isfinite(out).all()
    with pytest.raises(ValueError, match="missing input buffers: normal"):
        denoiser.denoise({k: v for k, v in buffers.items() if k != "normal"})


def test_the_richest_feature_set_that_fits_the_layers_is_chosen():
    full = {"color", "color_var", "albedo", "albedo_var", "normal", "normal_var", "depth", "visibility",
            "visibility_var"}
    assert feature_set_for(full) == "full"
    assert feature_set_for({"color", "albedo", "normal", "depth"}) == "albedo_normal"
    assert feature_set_for({"color", "albedo"}) is None
