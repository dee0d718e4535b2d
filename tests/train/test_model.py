import torch

from pipeline.train.kernels import apply_kernels
from pipeline.train.model import KPCN
from pipeline.train.preprocess import IN_CHANNELS


def test_untrained_network_is_a_box_filter_at_any_size():
    torch.manual_seed(0)
    model = KPCN(IN_CHANNELS, kernel_size=5, blocks=2, channels=8)
    for h, w in [(16, 16), (13, 21), (3, 2)]:
        x, color = torch.randn(2, IN_CHANNELS, h, w), torch.rand(2, 3, h, w)
        out = model(x, color)
        assert out.shape == (2, 3, h, w)
        torch.testing.assert_close(out, apply_kernels(color, torch.full((2, 25, h, w), 1 / 25)))


def test_kernels_are_normalised_after_training_steps():
    torch.manual_seed(0)
    model = KPCN(IN_CHANNELS, kernel_size=3, blocks=1, channels=8)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    x, color, target = torch.randn(2, IN_CHANNELS, 8, 8), torch.rand(2, 3, 8, 8), torch.rand(2, 3, 8, 8)
    for _ in range(5):
        opt.zero_grad()
        ((model(x, color) - target) ** 2).mean().backward()
        opt.step()
    k = model.kernels(x)
    assert k.shape == (2, 9, 8, 8) and torch.all(k >= 0)
    torch.testing.assert_close(k.sum(dim=1), torch.ones(2, 8, 8))
    assert k.std() > 0  # no longer uniform
