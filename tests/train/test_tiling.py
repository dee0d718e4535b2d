import numpy as np
import pytest
import torch

from pipeline.train.checkpoint import Denoiser
from pipeline.train.model import DenoisingNet
from pipeline.train.tiling import tiled
from schemas.run import TrainingConfig
from tests.train.helpers import CONFIGS, random_buffers, randomize


@pytest.mark.parametrize("cfg", [TrainingConfig(device="cpu"), CONFIGS["sequential3"], CONFIGS["parallel2"]],
                         ids=["default", "sequential3", "parallel2"])
def test_tiled_equals_untiled(cfg):
    model = randomize(DenoisingNet(cfg), std=0.1).eval()
    b = random_buffers(1, 45, 70)
    with torch.no_grad():
        whole = model(b)
        for tile in (8, 24):
            out = tiled(model, b, tile, model.radius, model.alignment, torch.device("cpu"))
            assert out.shape == whole.shape
            torch.testing.assert_close(out, whole, rtol=1e-5, atol=1e-5)


def test_denoiser_tiles_bound_the_region_size():
    model = randomize(DenoisingNet(TrainingConfig(device="cpu")), std=0.1)
    seen = []
    denoiser = Denoiser(model, TrainingConfig(), 0, torch.device("cpu"))
    forward = denoiser.model.forward
    denoiser.model.forward = lambda b: (seen.append(tuple(b["color"].shape[-2:])), forward(b))[1]
    buffers = {k: v[0].permute(1, 2, 0).numpy() for k, v in random_buffers(1, 50, 33).items()}
    small = denoiser.denoise(buffers, tile=16)
    assert max(h * w for h, w in seen) <= (16 + 2 * model.radius) ** 2 and len(seen) == 4 * 3
    np.testing.assert_allclose(small, denoiser.denoise(buffers, tile=512), rtol=1e-5, atol=1e-5)
