"""The colour + albedo + normal feature set: reads only those buffers, trains, and denoises
renders that have nothing else."""
import numpy as np
import pytest

from pipeline.train.checkpoint import load_denoiser
from pipeline.train.model import DenoisingNet
from pipeline.train.preprocess import AUX, features, input_buffers
from schemas.features import FEATURE_SETS, feature_layout
from schemas.run import ARCHITECTURE_FIELDS, TrainingConfig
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


@pytest.mark.parametrize("feature_set", list(FEATURE_SETS))
def test_each_feature_set_computes_its_declared_channels_from_its_buffers(feature_set):
    """The one table (``schemas.features``) is what preprocessing computes: every auxiliary
    feature has its function and channel count, read from the set's buffers alone."""
    spec = FEATURE_SETS[feature_set]
    b = {k: v for k, v in random_buffers(1, 16, 16).items() if k in spec.buffers}
    for name, channels in spec.aux.items():
        assert AUX[name](b).shape == (1, channels, 16, 16), name
    assert features(b, "log", feature_set).shape[1] == sum(feature_layout("log", feature_set).values())
    assert input_buffers(feature_set) == spec.buffers


def test_architecture_fields_are_the_ones_that_change_the_network():
    """Derived from the fields' marks: each changes the network's weights or their meaning; no
    other field does."""
    base = TrainingConfig(device="cpu")
    other = {"feature_set": "albedo_normal", "color_features": "decomposed", "normalization": "zca",
             "backbone": "unet", "block": "bottleneck", "residual": False, "blocks": 3, "repeats": 2, "channels": 16,
             "reconstruction": "direct", "kernel_size": 7, "kernel_norm": "l2", "factorize": True,
             "albedo_kernel_size": 3, "scales": 2, "multiscale": "parallel", "oidn_network": "rt_hdr"}
    assert set(ARCHITECTURE_FIELDS) == set(other)
    assert "steps" not in ARCHITECTURE_FIELDS and "learning_rate" not in ARCHITECTURE_FIELDS
    shapes = {k: tuple(v.shape) for k, v in DenoisingNet(base).state_dict().items()}
    for name in ("feature_set", "color_features", "blocks", "channels", "kernel_size", "scales", "factorize"):
        net = DenoisingNet(base.model_copy(update={name: other[name]}))
        assert {k: tuple(v.shape) for k, v in net.state_dict().items()} != shapes, name
    from pipeline.train.family import build_model

    oidn = build_model(base.model_copy(update={"oidn_network": other["oidn_network"]}))
    assert {k: tuple(v.shape) for k, v in oidn.state_dict().items()} != shapes
