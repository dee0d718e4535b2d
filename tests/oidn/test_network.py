"""The U-Net's shapes and weights interface; OIDN's transfer functions."""
import numpy as np
import pytest
import torch

from pipeline.oidn import transfer
from pipeline.oidn.network import UNet, from_weights, size_of, to_weights


@pytest.mark.parametrize("size,params", [("small", 316_579), ("default", 914_627), ("large", 3_841_475)])
def test_unet_sizes_and_shapes(size, params):
    model = UNet(3, size)
    assert sum(p.numel() for p in model.parameters()) == params  # OIDN's own rt_hdr* counts
    assert model(torch.zeros(2, 3, 16, 32)).shape == (2, 3, 16, 32)
    with pytest.raises(ValueError, match="multiples of 16"):
        model(torch.zeros(1, 3, 20, 16))


def test_weights_round_trip_and_bad_weights_are_named():
    model = UNet(9, "small")
    tensors = to_weights(model)
    assert size_of(tensors) == (9, "small") and list(tensors)[0] == "enc_conv0.weight"
    again = from_weights(tensors)
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), again.state_dict().values()))
    with pytest.raises(ValueError, match="missing.*dec_conv0.bias"):
        from_weights({k: v for k, v in tensors.items() if k != "dec_conv0.bias"})
    with pytest.raises(ValueError, match="enc_conv1.weight.*needs"):
        from_weights({**tensors, "enc_conv1.weight": np.zeros((32, 16, 3, 3), np.float32)})


def test_pu_is_normalised_at_65504_and_inverts():
    y = torch.tensor([0.0, 1e-7, 1e-3, 0.5, 1.0, 100.0, 65504.0])
    assert float(transfer.pu_forward(y)[-1]) == pytest.approx(1.0, abs=1e-6)
    assert torch.allclose(transfer.pu_inverse(transfer.pu_forward(y)), y, rtol=1e-4, atol=1e-9)
    assert torch.allclose(transfer.srgb_inverse(transfer.srgb_forward(y[:5])), y[:5], rtol=1e-4, atol=1e-9)


def test_transfer_has_finite_gradients_at_zero():
    x = torch.zeros(1, 3, 4, 4, requires_grad=True)
    scale = torch.ones(1)
    (transfer.forward(x, transfer.PU, scale).sum() + transfer.forward(x, transfer.SRGB, scale).sum()).backward()
    assert torch.isfinite(x.grad).all()


def test_autoexposure_and_output_scale():
    color = torch.full((2, 3, 40, 24), 2.0)
    color[1] = 0.0
    scale = transfer.autoexposure(color)
    assert scale[0] == pytest.approx(0.18 / 2.0, rel=1e-5) and scale[1] == 1.0  # no bin above 1e-8: 1
    x = transfer.forward(color, transfer.PU, scale)
    assert torch.allclose(transfer.inverse(x, transfer.PU, scale), color, rtol=1e-4)
    assert transfer.inverse(x, transfer.PU, torch.zeros(2)).abs().max() == 0  # zero scale: zero output


def test_aux_clamps_and_padding():
    normal = torch.tensor([-2.0, 0.0, float("nan")]).view(1, 3, 1, 1)
    assert transfer.aux_normal(normal).flatten().tolist() == [0.0, 0.5, 0.5]
    assert transfer.aux_albedo(torch.tensor([-1.0, 0.5, 3.0]).view(1, 3, 1, 1)).flatten().tolist() == [0, 0.5, 1]
    padded = transfer.pad(torch.ones(1, 3, 17, 32))
    assert padded.shape == (1, 3, 32, 32) and padded[..., 17:, :].abs().max() == 0
