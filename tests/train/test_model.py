import pytest
import torch

from pipeline.train.blocks import Block, BlockStack
from pipeline.train.cost import model_cost
from pipeline.train.kernels import apply_kernels
from pipeline.train.model import DenoisingNet
from pipeline.train.reconstruct import PointwiseConv
from schemas.run import TrainingConfig
from tests.train.helpers import CONFIGS, random_buffers, randomize


@pytest.mark.parametrize("name", list(CONFIGS))
def test_every_configuration_runs_at_any_size_and_trains(name):
    torch.manual_seed(0)
    cfg = CONFIGS[name]
    model = DenoisingNet(cfg)
    for h, w in [(13, 21), (16, 16)]:
        out = model(random_buffers(2, h, w))
        assert out.shape == (2, 3, h, w) and torch.isfinite(out).all()
    b = random_buffers(2, 16, 16, seed=1)
    target = b["color"].flip(-1)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(3):
        opt.zero_grad()
        loss = ((model(b) - target) ** 2).mean()
        loss.backward()
        assert all(torch.isfinite(p.grad).all() for p in model.parameters() if p.grad is not None)
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < losses[0]


def test_untrained_networks_start_as_box_filter_or_identity():
    b = random_buffers(1, 12, 10)
    box = apply_kernels(b["color"], torch.full((1, 9, 12, 10), 1 / 9))
    torch.testing.assert_close(DenoisingNet(CONFIGS["kernel"])(b), box)
    torch.testing.assert_close(DenoisingNet(CONFIGS["sum"])(b), box)
    for name in ("direct", "l2_decomposed", "factorized_direct"):
        torch.testing.assert_close(DenoisingNet(CONFIGS[name])(b), b["color"], rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("name", ["kernel", "plain_bottleneck_2x2", "factorized", "sequential3", "parallel2", "unet"])
def test_outputs_read_no_further_than_the_stated_radius(name):
    """Perturb one pixel of every buffer: outputs beyond ``radius`` must not change."""
    cfg = CONFIGS[name]
    model = randomize(DenoisingNet(cfg))
    side = 2 * model.radius + 24 if name != "unet" else 2 * model.radius + 16
    b = random_buffers(1, side, side)
    c = side // 2
    poked = {k: v.clone() for k, v in b.items()}
    for v in poked.values():
        v[..., c, c] += 0.5
    with torch.no_grad():
        diff = (model(poked) - model(b)).abs().amax(dim=(0, 1))
    ys, xs = torch.nonzero(diff > 0, as_tuple=True)
    assert len(ys) > 0
    reach = int(max((ys - c).abs().max(), (xs - c).abs().max()))
    assert reach <= model.radius, (name, reach, model.radius)


def test_m_by_n_networks_share_weights_across_repeats():
    stack = BlockStack(15, 16, blocks=3, repeats=4, kind="basic", residual=True)
    once = BlockStack(15, 16, blocks=3, repeats=1, kind="basic", residual=True)
    assert sum(p.numel() for p in stack.parameters()) == sum(p.numel() for p in once.parameters())
    once.load_state_dict(stack.state_dict())
    x = torch.randn(1, 15, 9, 9)
    h = torch.relu(once.head(x))
    for _ in range(4):
        for block in once.blocks:
            h = block(h)
    torch.testing.assert_close(stack(x), h)


def test_bottleneck_block_is_the_seeds_64_32_32_32_64():
    block = Block(64, "bottleneck", residual=True)
    assert [(c.in_channels, c.out_channels, c.kernel_size[0]) for c in block.convs] == [
        (64, 32, 1), (32, 32, 3), (32, 32, 3), (32, 64, 1)]
    plain = Block(64, "bottleneck", residual=False)
    plain.load_state_dict(block.state_dict())
    x = torch.randn(1, 64, 6, 6)
    assert not torch.allclose(block(x), plain(x))


@pytest.mark.parametrize("name", list(CONFIGS))
def test_cost_counts_every_parameter(name):
    cost = model_cost(CONFIGS[name], side=32)
    assert cost.params == sum(p.numel() for p in DenoisingNet(CONFIGS[name]).parameters())
    assert cost.flops_per_mpx > 0


def test_cost_of_the_default_model_by_hand():
    cfg = TrainingConfig()
    c, k, f = cfg.channels, cfg.kernel_size, 15  # features: 3 log colour + 12 others
    params = (f * 9 * c + c) + 4 * (c * 9 * c + c) + (c * k * k + k * k)
    flops = 2 * (f * 9 * c + 4 * c * 9 * c + c * k * k) + 2 * k * k * 3
    cost = model_cost(cfg)
    assert cost.params == params
    assert cost.flops_per_mpx == pytest.approx(flops * 1e6)
    repeated = model_cost(cfg.model_copy(update={"repeats": 3}))
    assert repeated.params == params
    assert repeated.flops_per_mpx == pytest.approx((flops + 2 * 2 * 4 * c * 9 * c) * 1e6)


def test_pointwise_conv_equals_a_1x1_conv_and_returns_channels_first():
    torch.manual_seed(0)
    pointwise = PointwiseConv(8, 5)
    x = torch.randn(2, 8, 7, 9)
    for layout in (torch.contiguous_format, torch.channels_last):
        out = pointwise(x.contiguous(memory_format=layout))
        assert out.is_contiguous()
        torch.testing.assert_close(out, torch.nn.functional.conv2d(x, pointwise.weight, pointwise.bias))
