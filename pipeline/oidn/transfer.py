"""OIDN's input and output processing, in torch, on (N, C, H, W) float32 images.

What OIDN's RT filter does around its U-Net (RenderKit/oidn ``core/color.h``,
``devices/cpu/cpu_{autoexposure,input_process,output_process}``), so that a torch forward
reproduces it and a loss can be computed where the network works (the transferred space):

- HDR colour (linear, any range): times the input scale (``autoexposure`` unless given), NaN -> 0,
  clamped to [0, float max], then the PU curve normalised so that 65504 maps to 1 (``PU``);
- LDR colour and the albedo prefilter's albedo: clamped to [0, 1], then the sRGB curve (``SRGB``);
- the normal prefilter's normal: clamped to [-1, 1], then x 0.5 + 0.5, no curve (``NORMAL``);
- auxiliary albedo (beside colour): clamped to [0, 1]; auxiliary normal: clamped to [-1, 1] then
  x 0.5 + 0.5; channel order colour, albedo, normal;
- zero padding at the bottom and right to multiples of 16 (the U-Net's four poolings);
- output: cropped, NaN -> 0, clamped at 0, inverse curve, (normal: x 2 - 1, >= -1), (not HDR: <= 1),
  divided by the input scale (0 for a zero scale).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
import torch.nn.functional as F

from pipeline.oidn.network import ALIGNMENT

FLOAT_MAX = float(torch.finfo(torch.float32).max)
#: Maximum HDR value; the PU curve is normalised to map it to 1.
HDR_MAX = 65504.0
LUMINANCE = (0.212671, 0.715160, 0.072169)
_AE_BIN, _AE_KEY, _AE_EPS = 16, 0.18, 1e-8
# PU2 fit (Aydin et al. 2008) as OIDN's runtime has it: linear, power and log segments.
_PU = dict(a=1.41283765e03, b=1.64593172e00, c=4.31384981e-01, d=-2.94139609e-03, e=1.92653254e-01,
           f=6.26026094e-03, g=9.98620152e-01, y0=1.57945760e-06, y1=3.22087631e-02, x0=2.23151711e-03,
           x1=3.70974749e-01)
_SRGB = dict(a=12.92, b=1.055, c=1.0 / 2.4, d=-0.055, y0=0.0031308, x0=0.04045)


def _pu(y: torch.Tensor) -> torch.Tensor:
    p = _PU
    power = p["b"] * torch.pow(y.clamp(min=p["y0"]), p["c"]) + p["d"]  # clamped: finite gradients at 0
    log = p["e"] * torch.log(y + p["f"]) + p["g"]
    return torch.where(y <= p["y0"], p["a"] * y, torch.where(y <= p["y1"], power, log))


def _pu_inv(x: torch.Tensor) -> torch.Tensor:
    p = _PU
    power = torch.pow(((x.clamp(min=p["x0"]) - p["d"]) / p["b"]), 1.0 / p["c"])
    exp = torch.exp((x - p["g"]) / p["e"]) - p["f"]
    return torch.where(x <= p["x0"], x / p["a"], torch.where(x <= p["x1"], power, exp))


_PU_NORM = float(_pu(torch.tensor(HDR_MAX, dtype=torch.float32)))


def pu_forward(y: torch.Tensor) -> torch.Tensor:
    """OIDN's PU transfer of linear values y >= 0, normalised so that ``HDR_MAX`` -> 1."""
    return _pu(y) / _PU_NORM


def pu_inverse(x: torch.Tensor) -> torch.Tensor:
    """Inverse of ``pu_forward``."""
    return _pu_inv(x * _PU_NORM)


def srgb_forward(y: torch.Tensor) -> torch.Tensor:
    """The sRGB curve on linear y in [0, 1]."""
    s = _SRGB
    return torch.where(y <= s["y0"], s["a"] * y, s["b"] * torch.pow(y.clamp(min=s["y0"]), s["c"]) + s["d"])


def srgb_inverse(x: torch.Tensor) -> torch.Tensor:
    """Inverse of ``srgb_forward``."""
    s = _SRGB
    return torch.where(x <= s["x0"], x / s["a"], torch.pow((x.clamp(min=s["x0"]) - s["d"]) / s["b"], 1.0 / s["c"]))


@dataclass(frozen=True)
class Transfer:
    """How a filter's main input is processed: its ``curve``, whether it is HDR (no upper clamp,
    autoexposure) and whether it is signed (a normal, [-1, 1])."""

    curve: Literal["pu", "srgb", "linear"]
    hdr: bool = False
    snorm: bool = False


PU = Transfer("pu", hdr=True)
SRGB = Transfer("srgb")
NORMAL = Transfer("linear", snorm=True)
_CURVES = {"pu": (pu_forward, pu_inverse), "srgb": (srgb_forward, srgb_inverse),
           "linear": (lambda x: x, lambda x: x)}


def _sanitize(x: torch.Tensor, lo: float, hi: float) -> torch.Tensor:
    return torch.nan_to_num(x, nan=0.0, posinf=FLOAT_MAX, neginf=-FLOAT_MAX).clamp(lo, hi)


def autoexposure(color: torch.Tensor) -> torch.Tensor:
    """OIDN's input scale (N,) of linear HDR ``color`` (N, 3, H, W): 0.18 / 2^(mean log2 of the
    luminance means of ceil(H/16) x ceil(W/16) bins, over bins above 1e-8); 1 where none is."""
    n, _, h, w = color.shape
    lum = torch.einsum("nchw,c->nhw", _sanitize(color, 0.0, FLOAT_MAX).double(),
                       torch.tensor(LUMINANCE, dtype=torch.float64, device=color.device))
    bins = []
    for length in (h, w):
        count = -(-length // _AE_BIN)
        edges = torch.arange(1, count, device=color.device) * length // count
        bins.append((torch.bucketize(torch.arange(length, device=color.device), edges, right=True), count))
    (rows, bh), (cols, bw) = bins
    index = (rows[:, None] * bw + cols[None, :]).reshape(-1)
    sums = torch.zeros(n, bh * bw, dtype=torch.float64, device=color.device).index_add_(1, index, lum.reshape(n, -1))
    means = sums / torch.bincount(index, minlength=bh * bw)
    valid = means > _AE_EPS
    log_mean = torch.where(valid, torch.log2(means.clamp(min=_AE_EPS)), 0.0).sum(1) / valid.sum(1).clamp(min=1)
    return torch.where(valid.any(1), _AE_KEY / torch.exp2(log_mean), 1.0).float()


def input_scale(color: torch.Tensor, transfer: Transfer, scale: float | torch.Tensor | None = None) -> torch.Tensor:
    """The (N,) input scale OIDN uses for main input ``color`` (N, 3, H, W): ``scale`` if given,
    else ``autoexposure`` for HDR and 1 otherwise."""
    if scale is not None:
        return torch.as_tensor(scale, dtype=torch.float32, device=color.device).expand(color.shape[0])
    return autoexposure(color) if transfer.hdr else torch.ones(color.shape[0], device=color.device)


def forward(x: torch.Tensor, transfer: Transfer, scale: torch.Tensor) -> torch.Tensor:
    """Main input (N, 3, H, W) linear -> the network's space (``transfer``, per-image ``scale`` (N,))."""
    x = _sanitize(x * scale[:, None, None, None], -1.0 if transfer.snorm else 0.0, FLOAT_MAX if transfer.hdr else 1.0)
    if transfer.snorm:
        x = x * 0.5 + 0.5
    return _CURVES[transfer.curve][0](x)


def inverse(y: torch.Tensor, transfer: Transfer, scale: torch.Tensor) -> torch.Tensor:
    """Network output (N, 3, H, W) -> linear, the inverse of ``forward`` with OIDN's clamps."""
    x = _CURVES[transfer.curve][1](_sanitize(y, 0.0, FLOAT_MAX))
    if transfer.snorm:
        x = (x * 2.0 - 1.0).clamp(min=-1.0)
    if not transfer.hdr:
        x = x.clamp(max=1.0)
    out_scale = torch.where(scale != 0, 1.0 / torch.where(scale != 0, scale, 1.0), 0.0)
    return x * out_scale[:, None, None, None]


def aux_albedo(albedo: torch.Tensor) -> torch.Tensor:
    """Auxiliary albedo (N, 3, H, W) as the network sees it: NaN -> 0, clamped to [0, 1]."""
    return _sanitize(albedo, 0.0, 1.0)


def aux_normal(normal: torch.Tensor) -> torch.Tensor:
    """Auxiliary normal (N, 3, H, W) as the network sees it: clamped to [-1, 1], then x 0.5 + 0.5."""
    return _sanitize(normal, -1.0, 1.0) * 0.5 + 0.5


def pad(x: torch.Tensor) -> torch.Tensor:
    """``x`` (N, C, H, W) zero-padded at the bottom and right to multiples of ``ALIGNMENT``."""
    h, w = x.shape[-2:]
    return F.pad(x, (0, -w % ALIGNMENT, 0, -h % ALIGNMENT))


def encode(main: torch.Tensor, transfer: Transfer, scale: torch.Tensor, albedo: torch.Tensor | None = None,
           normal: torch.Tensor | None = None) -> torch.Tensor:
    """The network input: ``forward(main)``, then the auxiliary albedo and normal when given,
    concatenated on channels and padded: (N, 3 | 6 | 9, H16, W16)."""
    parts = [forward(main, transfer, scale)]
    if albedo is not None:
        parts.append(aux_albedo(albedo))
    if normal is not None:
        parts.append(aux_normal(normal))
    return pad(torch.cat(parts, 1))


def decode(y: torch.Tensor, transfer: Transfer, scale: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """The filter output (N, 3, H, W) linear from the network's (N, 3, H16, W16): cropped to
    ``size`` (H, W), then ``inverse``."""
    return inverse(y[..., :size[0], :size[1]], transfer, scale)
