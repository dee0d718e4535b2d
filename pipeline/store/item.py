"""One dataset item in memory: both half buffers at every ladder rung, plus its reference.

Buffers are dicts name -> array. Names are the features of ``FEATURE_CHANNELS`` and the same
with ``_var`` (variance of the per-pixel mean). Shapes: (H, W, C) float32, linear HDR; colour is
never clamped. On disk (and straight out of the renderer) a half is one packed array
(L, H, W, ``PACKED_WIDTH``) whose last axis holds every buffer in ``buffer_names()`` order;
``pack_half`` and ``unpack_half`` convert between the two forms.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Feature -> channel count, in storage order.
FEATURE_CHANNELS: dict[str, int] = {"color": 3, "albedo": 3, "normal": 3, "depth": 1, "visibility": 1}
#: Feature -> channel suffixes (names of the packed channels, e.g. ``normal_var.Y``).
CHANNEL_SUFFIXES: dict[str, tuple[str, ...]] = {
    "color": ("R", "G", "B"), "albedo": ("R", "G", "B"), "normal": ("X", "Y", "Z"),
    "depth": ("T",), "visibility": ("V",),
}


def buffer_names() -> list[str]:
    """Every stored buffer name: each feature followed by its ``_var``."""
    return [n for f in FEATURE_CHANNELS for n in (f, f + "_var")]


def buffer_slices() -> dict[str, slice]:
    """Buffer name -> its channels on the last axis of a packed half, in ``buffer_names()`` order."""
    out, c = {}, 0
    for name in buffer_names():
        n = FEATURE_CHANNELS[name.removesuffix("_var")]
        out[name] = slice(c, c + n)
        c += n
    return out


def packed_channels() -> list[str]:
    """Name of every channel of a packed half, e.g. ``['color.R', ..., 'visibility_var.V']``."""
    return [f"{name}.{s}" for name in buffer_names() for s in CHANNEL_SUFFIXES[name.removesuffix("_var")]]


#: Channels of a packed half: every feature's channels and its variance's (22).
PACKED_WIDTH = 2 * sum(FEATURE_CHANNELS.values())


def pack_half(bufs: dict[str, np.ndarray]) -> np.ndarray:
    """Buffer dict (each (..., C_name)) -> one float32 (..., ``PACKED_WIDTH``) array."""
    return np.concatenate([np.asarray(bufs[n], dtype=np.float32) for n in buffer_names()], axis=-1)


def unpack_half(packed: np.ndarray) -> dict[str, np.ndarray]:
    """Packed (..., ``PACKED_WIDTH``) array -> buffer dict of views into it (no copy)."""
    return {name: packed[..., s] for name, s in buffer_slices().items()}


@dataclass
class Item:
    """``halves['A'|'B'][name]`` is (L, H, W, C) float32 with L = len(ladder); rung l holds
    ``ladder[l]`` spp per half. ``reference`` is (H, W, 3) float32 or None."""

    index: int
    ladder: list[int]
    halves: dict[str, dict[str, np.ndarray]]
    reference: np.ndarray | None
    attrs: dict = field(default_factory=dict)

    @property
    def split(self) -> str:
        return str(self.attrs.get("split", "train"))

    @property
    def total_spps(self) -> list[int]:
        """Total spp of the full-buffer estimates this item offers: 2 x each rung."""
        return [2 * s for s in self.ladder]

    def half(self, name: str, spp: int) -> dict[str, np.ndarray]:
        """Half buffer ``name`` ('A' or 'B') at per-half ``spp`` (a ladder rung)."""
        rung = self._rung(spp)
        return {k: v[rung] for k, v in self.halves[name].items()}

    def buffers(self, spp: int) -> dict[str, np.ndarray]:
        """Full-buffer estimate at total ``spp`` (= 2 x a rung): mean (A+B)/2, variance of that
        mean (var_A + var_B)/4."""
        if spp % 2:
            raise ValueError(f"total spp {spp} is odd; full buffers exist at {self.total_spps}")
        a, b = self.half("A", spp // 2), self.half("B", spp // 2)
        out = {}
        for k in a:
            out[k] = (0.5 * (a[k] + b[k]) if not k.endswith("_var") else 0.25 * (a[k] + b[k])).astype(np.float32)
        return out

    def _rung(self, spp: int) -> int:
        try:
            return self.ladder.index(spp)
        except ValueError:
            raise ValueError(f"spp {spp} is not a ladder rung; the ladder is {self.ladder}") from None
