"""Choose the Mitsuba variant at run time: cuda_ad_rgb on a working GPU, else llvm_ad_rgb
(with DRJIT_LIBLLVM_PATH pointed at the newest libLLVM >= 16), else scalar_rgb with a warning."""
from __future__ import annotations

import glob
import os
import re
import warnings
from functools import cache

_LLVM_GLOBS = (
    "/usr/lib/x86_64-linux-gnu/libLLVM*.so*",
    "/usr/lib/aarch64-linux-gnu/libLLVM*.so*",
    "/usr/lib/llvm-*/lib/libLLVM*.so*",
    "/usr/local/lib/libLLVM*.so*",
)


def find_libllvm(min_major: int = 16) -> str | None:
    """Path of the newest libLLVM shared library with major version >= ``min_major``, or None."""
    best: tuple[int, str] | None = None
    for pattern in _LLVM_GLOBS:
        for path in glob.glob(pattern):
            m = re.search(r"libLLVM(?:-|\.so\.)(\d+)", os.path.basename(path))
            if m is None:
                continue
            major = int(m.group(1))
            if major >= min_major and (best is None or major > best[0]):
                best = (major, path)
    return best[1] if best else None


def _cuda_available() -> bool:
    if os.environ.get("MCDP_DISABLE_CUDA"):
        return False
    return any(os.path.exists(p) for p in ("/dev/nvidia0", "/dev/nvidiactl"))


@cache
def select_variant(preferred: str | None = None) -> str:
    """Set and return the Mitsuba variant. ``preferred`` (or env MCDP_VARIANT) forces one.

    Order: cuda_ad_rgb (GPU present and it initialises), llvm_ad_rgb (libLLVM >= 16 found),
    scalar_rgb (with a warning: ~3x slower and Python integrators are unusable there)."""
    import mitsuba as mi

    preferred = preferred or os.environ.get("MCDP_VARIANT")
    candidates = [preferred] if preferred else []
    if _cuda_available():
        candidates.append("cuda_ad_rgb")
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        lib = find_libllvm()
        if lib:
            os.environ["DRJIT_LIBLLVM_PATH"] = lib
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        candidates.append("llvm_ad_rgb")
    candidates.append("scalar_rgb")
    errors = []
    for variant in candidates:
        try:
            mi.set_variant(variant)
            if variant != "scalar_rgb":
                import drjit as dr

                dr.zeros(mi.Float, 4).numpy()  # force backend initialisation now
            if variant == "scalar_rgb":
                warnings.warn(
                    "Mitsuba runs scalar_rgb (no GPU, no libLLVM >= 16): expect ~3x slower renders. "
                    "Install libllvm19 (make bootstrap) for llvm_ad_rgb.",
                    RuntimeWarning,
                    stacklevel=2,
                )
            return variant
        except Exception as exc:  # a variant that fails to initialise: try the next
            errors.append(f"{variant}: {exc}")
    raise RuntimeError("no Mitsuba variant could be initialised: " + "; ".join(errors))
