import numpy as np
import pytest
import torch
import torch.nn.functional as F

from pipeline.train.kernels import apply_kernels, normalize_kernels


def _direct(color: np.ndarray, kernels: np.ndarray, mode: str) -> np.ndarray:
    """Reference: explicit loop over kernel offsets on a numpy-padded image."""
    n, c, h, w = color.shape
    k = int(round(kernels.shape[1] ** 0.5))
    r = k // 2
    padded = np.pad(color, ((0, 0), (0, 0), (r, r), (r, r)), mode={"reflect": "reflect", "replicate": "edge"}[mode])
    out = np.zeros_like(color, dtype=np.float64)
    for dy in range(k):
        for dx in range(k):
            out += kernels[:, None, dy * k + dx] * padded[:, :, dy:dy + h, dx:dx + w]
    return out


@pytest.mark.parametrize("k,mode", [(3, "reflect"), (5, "reflect"), (5, "replicate"), (7, "replicate")])
def test_equals_direct_weighted_sum(k, mode):
    g = torch.Generator().manual_seed(k)
    color = torch.rand(2, 3, 9, 11, generator=g) * 5
    kernels = torch.randn(2, k * k, 9, 11, generator=g)  # unnormalised, signed: any weights
    out = apply_kernels(color, kernels, padding=mode)
    assert out.shape == color.shape
    np.testing.assert_allclose(out.numpy(), _direct(color.double().numpy(), kernels.double().numpy(), mode),
                               rtol=1e-5, atol=1e-5)


def test_softmax_kernels_preserve_a_constant_image():
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(3, 49, 12, 10, generator=g) * 10
    kernels = normalize_kernels(logits, "softmax")
    assert torch.all(kernels >= 0)
    torch.testing.assert_close(kernels.sum(dim=1), torch.ones(3, 12, 10))
    color = torch.tensor([0.25, 3.0, 1200.0]).view(1, 3, 1, 1).expand(3, 3, 12, 10)
    out = apply_kernels(color, kernels)
    assert torch.max(torch.abs(out - color) / color) < 1e-6


def test_centre_one_hot_is_identity_and_tiny_images_work():
    color = torch.rand(1, 3, 2, 3)
    kernels = torch.zeros(1, 25, 2, 3)
    kernels[:, 12] = 1.0
    assert torch.equal(apply_kernels(color, kernels), color)  # 2 px < radius 2: falls back to replicate
    with pytest.raises(ValueError, match="k\\*k"):
        apply_kernels(color, torch.zeros(1, 24, 2, 3))


def test_l2_and_sum_normalisations():
    g = torch.Generator().manual_seed(1)
    w = torch.randn(2, 25, 6, 7, generator=g)
    l2 = normalize_kernels(w, "l2")
    torch.testing.assert_close(l2.norm(dim=1), torch.ones(2, 6, 7))
    torch.testing.assert_close(l2 / l2[:, :1], w / w[:, :1])  # a rescaling per pixel
    summed = normalize_kernels(w, "sum")
    torch.testing.assert_close(summed.sum(dim=1), torch.ones(2, 6, 7), rtol=1e-4, atol=1e-4)
    assert (summed < 0).any()  # signed weights survive: not limited to positive kernels
    assert torch.isfinite(normalize_kernels(torch.zeros(1, 9, 2, 2), "sum")).all()
    assert torch.isfinite(normalize_kernels(torch.zeros(1, 9, 2, 2), "l2")).all()
    with pytest.raises(ValueError, match="normalisation"):
        normalize_kernels(w, "max")


@pytest.mark.parametrize("k", [3, 7])
def test_kernel_application_gradients_match_autograd_of_unfold(k):
    """The hand-written backward of the shift-and-add loop against autograd through F.unfold."""
    g = torch.Generator().manual_seed(k)
    color = torch.rand(2, 3, 9, 11, generator=g, dtype=torch.float64, requires_grad=True)
    kernels = torch.rand(2, k * k, 9, 11, generator=g, dtype=torch.float64, requires_grad=True)
    grad = torch.rand(2, 3, 9, 11, generator=g, dtype=torch.float64)
    ours = torch.autograd.grad((apply_kernels(color, kernels) * grad).sum(), (color, kernels))
    r = k // 2
    patches = F.unfold(F.pad(color, (r, r, r, r), mode="reflect"), k).view(2, 3, k * k, 9, 11)
    reference = (patches * kernels[:, None]).sum(2)
    theirs = torch.autograd.grad((reference * grad).sum(), (color, kernels))
    for a, b in zip(ours, theirs):
        torch.testing.assert_close(a, b)
