"""Trained checkpoints as evaluation methods, and the bias/variance split of kernel predictors.

``kernel_split`` works through the public inference API only: it hooks every
``pipeline.train.kernels.KernelFilter`` layer during one untiled ``Denoiser.denoise`` call. Where exactly
one kernel application ran, on the noisy colour, and produced the output (a single-scale,
unfactorised kernel predictor), the same kernels K are applied to the reference y: K*y - y is the
bias, output - K*y = K*(x - y) the variance part. Any other model gets None.
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from pipeline.evaluate.names import OIDN_TUNED_NAME, RUN_MODEL_NAME
from pipeline.score.method import Buffers, KernelSplit
from pipeline.train.checkpoint import Denoiser, read_checkpoint
from pipeline.train.kernels import KernelFilter

#: Tolerances of the check that the hooked kernel application is the model's output.
RTOL, ATOL = 1e-4, 1e-5


def _hwc(t: torch.Tensor, h: int, w: int) -> np.ndarray:
    return t[0, :, :h, :w].permute(1, 2, 0).cpu().numpy().astype(np.float32)


def kernel_split(denoiser: Denoiser, buffers: Buffers, reference: np.ndarray) -> KernelSplit | None:
    """The model's output and its predicted kernels applied to ``reference`` (H, W, 3), or None
    when the model is not one kernel application on the noisy colour."""
    calls: list[tuple[KernelFilter, tuple, torch.Tensor]] = []
    hooks = [m.register_forward_hook(lambda mod, inputs, out: calls.append((mod, inputs, out)))
             for m in denoiser.model.modules() if isinstance(m, KernelFilter)]
    h, w = np.shape(buffers["color"])[:2]
    try:
        out = denoiser.denoise(buffers, tile=max(h, w))  # one tile: one kernel application
    finally:
        for hook in hooks:
            hook.remove()
    if len(calls) != 1:
        return None
    layer, (target, kernels), filtered = calls[0]
    color = np.nan_to_num(np.asarray(buffers["color"], dtype=np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    if (target.shape[0] != 1 or not np.allclose(_hwc(filtered, h, w), out, rtol=RTOL, atol=ATOL)
            or not np.allclose(_hwc(target, h, w), color, rtol=RTOL, atol=ATOL)):
        return None
    ref = torch.from_numpy(np.ascontiguousarray(reference, dtype=np.float32)).permute(2, 0, 1)[None].to(target)
    pad = (0, target.shape[-1] - w, 0, target.shape[-2] - h)
    if any(pad):
        ref = F.pad(ref, pad, mode="replicate")
    with torch.no_grad():
        filtered_ref = layer(ref, kernels)
    return KernelSplit(output=out, filtered_reference=_hwc(filtered_ref, h, w))


def run_model_name(path: str) -> str:
    """The method name of the run's own model (when ``evaluation.models`` is empty): 'kpcn', or
    ``OIDN_TUNED_NAME`` for a fine-tuned OIDN network."""
    return OIDN_TUNED_NAME if read_checkpoint(path)["config"].get("oidn_network") else RUN_MODEL_NAME


def device_name(device: torch.device) -> str:
    """'cpu', or 'cuda:N (GPU name)'."""
    if device.type == "cuda":
        return f"{device} ({torch.cuda.get_device_name(device)})"
    return str(device)
