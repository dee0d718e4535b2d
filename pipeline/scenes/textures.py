"""Reading texture files (``TextureRef``) into linear float arrays with Mitsuba's image loaders
(PNG, JPEG, OpenEXR, Radiance HDR, PFM, TGA, BMP), from plain files or from inside ``.usdz``
packages (``package.usdz[inner/path]``). Textures whose longest side exceeds the size limit are
downsampled (in linear space) on load, which bounds the memory a scene's textures take."""
from __future__ import annotations

import io
import zipfile
from functools import lru_cache

import numpy as np
from pxr import Ar

from pipeline.scenes.converted import TextureRef
from pipeline.scenes.errors import SceneError

_CHANNEL = {"r": 0, "g": 1, "b": 2, "a": 3}


def read_asset(path: str) -> bytes:
    """The bytes of a file, or of ``inner`` inside ``package.usdz[inner]`` (nested packages too)."""
    if not Ar.IsPackageRelativePath(path):
        with open(path, "rb") as f:
            return f.read()
    package, inner = Ar.SplitPackageRelativePathInner(path)
    try:
        with zipfile.ZipFile(_package_file(package)) as archive:
            return archive.read(inner)
    except (KeyError, zipfile.BadZipFile) as exc:
        raise SceneError(f"texture {path}: cannot read {inner!r} from package {package}: {exc}") from None


def _package_file(package: str):
    """A readable file object of a package path (itself possibly inside another package)."""
    return io.BytesIO(read_asset(package)) if Ar.IsPackageRelativePath(package) else package


@lru_cache(maxsize=4)
def _rgba(path: str, color_space: str, max_size: int) -> np.ndarray:
    """(H, W, 4) float32 texels of a file, decoded from sRGB per UsdUVTexture's rules ('sRGB'
    always, 'raw' never, 'auto' for 8-bit images with 3 or 4 channels) and downsampled so that
    the longest side is at most ``max_size``. Read-only; the last few are cached (shared by
    slots that use the same file)."""
    import mitsuba as mi

    stream = mi.MemoryStream()
    try:
        stream.write(read_asset(path))
    except OSError as exc:
        raise SceneError(f"texture {path}: {exc}") from None
    stream.seek(0)
    try:
        bitmap = mi.Bitmap(stream)
    except RuntimeError as exc:
        raise SceneError(f"texture {path}: not a readable image ({exc})") from None
    srgb = {"sRGB": True, "raw": False}.get(
        color_space, bitmap.component_format() == mi.Struct.Type.UInt8 and bitmap.channel_count() in (3, 4))
    bitmap.set_srgb_gamma(srgb)
    rgba = bitmap.convert(mi.Bitmap.PixelFormat.RGBA, mi.Struct.Type.Float32, srgb_gamma=False)
    del bitmap
    longest = max(rgba.width(), rgba.height())
    if longest > max_size:
        factor = max_size / longest
        rgba = rgba.resample([max(1, round(rgba.width() * factor)), max(1, round(rgba.height() * factor))])
    out = np.array(rgba, dtype=np.float32).reshape(rgba.height(), rgba.width(), 4)
    out.setflags(write=False)
    return out


def load_texture(ref: TextureRef) -> np.ndarray:
    """(H, W, len(ref.channels)) float32 linear: ``scale * texel + bias`` per channel letter, at
    most ``ref.max_size`` texels on the longest side."""
    rgba = _rgba(ref.path, ref.color_space, ref.max_size)
    index = [_CHANNEL[c] for c in ref.channels]
    contiguous = index == list(range(index[0], index[0] + len(index)))
    picked = rgba[..., index[0]:index[0] + len(index)] if contiguous else rgba[..., index]
    if all(v == 1.0 for v in ref.scale) and all(v == 0.0 for v in ref.bias):
        return np.array(picked, dtype=np.float32)
    return picked * np.asarray(ref.scale, np.float32) + np.asarray(ref.bias, np.float32)
