"""Evaluation report and nightly history: rows other tools can read without our code.

Error metrics (``relmse``, ``mse``, ``mape``, ``flip``; lower is better) and similarity metrics
(``ssim``, ``psnr``; higher is better) are per-image trimmed means (``MetricSettings.trim`` of
the per-pixel values dropped at each end), then plain means over the items of a scene.
"""
from __future__ import annotations

from pydantic import Field

from schemas.base import StrictModel


class MetricSettings(StrictModel):
    """How the numbers were computed. ``trim``: fraction of per-pixel values dropped at each end
    before averaging; ``flip_exposures``: HDR-FLIP's fixed (start, stop, count) exposure range in
    stops; ``flip_ppd``: its pixels per degree."""

    trim: float = Field(ge=0.0, lt=0.5)
    flip_exposures: tuple[float, float, int]
    flip_ppd: float = Field(gt=0.0)


class MethodInfo(StrictModel):
    """One method under evaluation. ``family``: input | baseline | oidn | model; ``device``: where
    it ran (and was timed); ``source``: checkpoint path of a model; ``params`` and
    ``flops_per_mpx`` (convolution FLOPs per megapixel, 2 per multiply-add) for models."""

    name: str
    family: str
    device: str
    source: str | None = None
    params: int | None = Field(None, ge=0)
    flops_per_mpx: float | None = Field(None, ge=0.0)


class ResultRow(StrictModel):
    """One method on one scene at one total spp, averaged over the held-out items.
    ``seconds_per_mpx`` is the median warm denoise wall time per megapixel (0 for the noisy
    input). ``n_items`` is how many items were averaged. ``nonfinite_values`` counts NaN/inf
    output values (pixels x channels, summed over items) and ``nonfinite_items`` the items with
    any; metrics of those items are computed with the non-finite values replaced by 0, so a row
    with ``nonfinite_items > 0`` is flagged, never silently clean. ``bias_relmse`` and
    ``variance_relmse`` split a kernel-predicting model's error: its predicted kernels applied to
    the reference give the bias (kernels * reference - reference), the rest is variance (output
    - kernels * reference); None for other methods."""

    method: str
    scene: str
    spp: int = Field(ge=1)
    relmse: float
    mse: float
    mape: float
    ssim: float
    psnr: float
    flip: float
    seconds_per_mpx: float
    n_items: int = Field(1, ge=1)
    nonfinite_values: int = Field(0, ge=0)
    nonfinite_items: int = Field(0, ge=0)
    bias_relmse: float | None = None
    variance_relmse: float | None = None


class StressCaseInfo(StrictModel):
    """One case of the stability suite: a real rendered item, corrupted or re-rendered."""

    name: str
    description: str
    spp: int = Field(ge=1, description="total spp of the noisy input")


class StabilityRow(StrictModel):
    """One method on one stress case. ``crashed``: it raised (``error`` holds the exception) or
    returned a wrong shape; then ``relmse`` and ``seconds_per_mpx`` are None. ``nonfinite``:
    NaN/inf output values; ``relmse`` is computed with them replaced by 0."""

    method: str
    case: str
    relmse: float | None = None
    nonfinite: int = Field(0, ge=0)
    crashed: bool = False
    error: str | None = None
    seconds_per_mpx: float | None = None

    @property
    def failed(self) -> bool:
        return self.crashed or self.nonfinite > 0


class ModelSelectionRow(StrictModel):
    """One model of the size sweep on one scene: its grid point, size, validation relMSE (mean
    over the scene's validation items and total spps) and whether the selection rule chose it
    (the smallest model by FLOPs within the tolerance of the scene's best)."""

    scene: str
    model: str
    blocks: int
    channels: int
    kernel_size: int
    params: int = Field(ge=0)
    flops_per_mpx: float = Field(ge=0.0)
    val_relmse: float
    chosen: bool = False


class EvaluationReport(StrictModel):
    store: str
    model: str | None = Field(None, description="checkpoint of the run's model (the first of ``models``)")
    models: dict[str, str] = Field(default_factory=dict, description="model method name -> checkpoint path")
    variant: str
    items: list[int]
    host: str = Field("", description="CPU (and GPU) of the machine the timings come from")
    metrics: MetricSettings | None = None
    methods: list[MethodInfo] = Field(default_factory=list)
    results: list[ResultRow]
    stress_cases: list[StressCaseInfo] = Field(default_factory=list)
    stability: list[StabilityRow] = Field(default_factory=list)
    selection_tolerance: float | None = Field(None, description="relative tolerance of the model selection")
    model_selection: list[ModelSelectionRow] = Field(default_factory=list)


class NightSummary(StrictModel):
    """One method at one total spp on one night, averaged over scenes."""

    method: str
    spp: int
    relmse: float
    ssim: float
    flip: float
    seconds_per_mpx: float


class Night(StrictModel):
    """One nightly evaluation: its date (ISO), report files relative to the history directory,
    summary numbers and the count of failing stability cells."""

    date: str
    report_json: str
    report_html: str | None = None
    summary: list[NightSummary]
    stability_failures: int = 0
    stability_cells: int = 0


class History(StrictModel):
    kind: str = "evaluation_history"
    nights: list[Night] = Field(default_factory=list)
