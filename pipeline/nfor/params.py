"""NFOR parameters (Bitterli et al. 2016), defaulting to the reference implementation's values but
for the regression weights' patch radius."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NlMeansParams:
    """One NL-means filter: patch radius F and window radius R in pixels, bandwidth k
    (dimensionless; the Rousselle distance is divided by k^2)."""

    patch_radius: int
    window_radius: int
    k: float


@dataclass(frozen=True)
class NforParams:
    """Every NFOR step's filter settings.

    ``prefilter``: feature cross-filtering (§5.1). ``regression_*``: collaborative first-order
    regression (§5.2), one pass per bandwidth in ``bandwidths``. ``mse_filter``: smoothing of the
    MSE estimates and of the selection map (§5.3). ``final_features``, ``final_bandwidth``:
    second pass (§5.4). ``regression_patch_radius`` is 2 (5 x 5 patches), not the reference's 3:
    on living-room, kitchen, bathroom and glass renders at 16-256 spp the error was 1-26% lower
    (living room 32 spp, 128 and 256 px: relMSE 0.87x and 0.90x Tungsten's, against 0.96x and
    0.95x with 3) and NFOR about 15% faster. ``ridge``: relative ridge added to the unit-diagonal (Jacobi-scaled)
    normal equations of every regression window. ``tile``: side in pixels of the block of
    output pixels processed at once (a unit of work for ``workers.map_blocks``); it bounds peak
    memory and does not change the result (up to float32 rounding). On the CPU it shrinks until
    every worker thread has a block (``tiles.balanced_tile``: a 64 x 64 image, one block of 64,
    ran 1.36x faster as four of 32 on 2 threads). 64 is about 15% faster than 32 (less halo, fewer
    calls) at about 40 MB of block temporaries per worker thread."""

    prefilter: NlMeansParams = NlMeansParams(patch_radius=3, window_radius=5, k=0.5)
    regression_patch_radius: int = 2
    regression_window_radius: int = 9
    bandwidths: tuple[float, float] = (0.5, 1.0)
    mse_filter: NlMeansParams = NlMeansParams(patch_radius=1, window_radius=9, k=1.0)
    final_features: NlMeansParams = NlMeansParams(patch_radius=3, window_radius=2, k=0.5)
    final_bandwidth: float = 1.0
    ridge: float = 1e-4
    tile: int = 64

    def __post_init__(self) -> None:
        if self.tile < 1:
            raise ValueError(f"tile must be >= 1 pixel, got {self.tile}")
        if len(self.bandwidths) != 2:
            raise ValueError(f"bandwidths must be two candidate k values, e.g. (0.5, 1.0); got {self.bandwidths}")
        if self.ridge < 0:
            raise ValueError(f"ridge must be >= 0, got {self.ridge}")
