"""Reading texture files (``TextureRef``) into linear float arrays with Mitsuba's image loaders
(PNG, JPEG, OpenEXR, Radiance HDR, PFM, TGA, BMP)."""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from pipeline.scenes.converted import TextureRef

_CHANNEL = {"r": 0, "g": 1, "b": 2, "a": 3}


@lru_cache(maxsize=32)
def _rgba(path: str, color_space: str) -> np.ndarray:
    """(H, W, 4) float32 texels of a file, decoded from sRGB per UsdUVTexture's rules:
    'sRGB' always, 'raw' never, 'auto' for 8-bit images with 3 or 4 channels."""
    import mitsuba as mi

    bitmap = mi.Bitmap(path)
    srgb = {"sRGB": True, "raw": False}.get(
        color_space, bitmap.component_format() == mi.Struct.Type.UInt8 and bitmap.channel_count() in (3, 4))
    bitmap.set_srgb_gamma(srgb)
    rgba = bitmap.convert(mi.Bitmap.PixelFormat.RGBA, mi.Struct.Type.Float32, srgb_gamma=False)
    out = np.array(rgba, dtype=np.float32).reshape(bitmap.height(), bitmap.width(), 4)
    out.setflags(write=False)
    return out


def load_texture(ref: TextureRef) -> np.ndarray:
    """(H, W, 3) for 'rgb', else (H, W, 1): ``scale * texel + bias``, float32, linear."""
    rgba = _rgba(ref.path, ref.color_space)
    scale, bias = np.asarray(ref.scale, np.float32), np.asarray(ref.bias, np.float32)
    if ref.channels == "rgb":
        return rgba[..., :3] * scale[:3] + bias[:3]
    c = _CHANNEL[ref.channels]
    return rgba[..., c:c + 1] * scale[c] + bias[c]
