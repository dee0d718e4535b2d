"""An item's reference image and what to record about it."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ItemReference:
    """``image``: (H, W, 3) float32 linear HDR; ``attrs``: the item's ``reference`` attrs
    (``kind``, total ``spp`` and how it was chosen); ``nonfinite``: values zeroed while rendering;
    ``seconds``: wall time of rendering (and denoising) it."""

    image: np.ndarray
    attrs: dict = field(default_factory=dict)
    nonfinite: int = 0
    seconds: float = 0.0
