"""Evaluation report and nightly history: rows other tools can read without our code.

Error metrics (``relmse``, ``mse``, ``mape``, ``flip``; lower is better) and similarity metrics
(``ssim``, ``psnr``; higher is better) are per-image trimmed means (``MetricSettings.trim`` of
the per-pixel values dropped at each end), then plain means over the items of a row. Headline
numbers come from ``test`` items only; the model-size sweep selects on ``validation`` items;
held-out items (a scene no split of the dataset has) are reported beside the test rows, marked.
"""
from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.base import StrictModel

#: Scene name of the rows aggregated over every test scene (items pooled).
ALL_SCENES = "all"
#: How a method fared on a stress case (``StabilityRow.verdict``), best first.
Verdict = Literal["ok", "degraded", "non-finite", "not applicable", "crashed"]
VERDICTS: tuple[str, ...] = ("ok", "degraded", "non-finite", "not applicable", "crashed")
#: The verdicts that are failures of the method (``not applicable`` is a limit of its input).
FAILURES: tuple[str, ...] = ("degraded", "non-finite", "crashed")
#: A paired comparison's call (``PairedComparison.call``): ``win``/``loss`` only where the bootstrap
#: interval of the difference excludes zero; ``at floor``: the cell's reference is too noisy to judge.
Call = Literal["win", "loss", "tie", "at floor", "reference"]
#: A cell is "at floor" when its mean reference floor exceeds this fraction of the best method's
#: floor-corrected relMSE.
FLOOR_FRACTION = 0.1
#: A stress case's relMSE above this multiple of the method's own on normal items is ``degraded``.
NORMAL_FACTOR = 2.0


class MetricSettings(StrictModel):
    """How the numbers were computed. ``trim``: fraction of per-pixel values dropped at each end
    before averaging; ``flip_exposures``: HDR-FLIP's fixed (start, stop, count) exposure range in
    stops; ``flip_ppd``: its pixels per degree."""

    trim: float = Field(ge=0.0, lt=0.5)
    flip_exposures: tuple[float, float, int]
    flip_ppd: float = Field(gt=0.0)


class TimingSettings(StrictModel):
    """Where ``seconds_per_mpx`` comes from: every method on one input of ``width`` x ``height``
    pixels (``source``: which item, and how it was enlarged), the same way for all: ``warmup``
    untimed runs, then the median (and interquartile range) of ``repeats`` timed runs, after
    every method already ran on the evaluation inputs; ``threads``: torch and OIDN CPU threads
    (None: torch's default), the same for every method; ``host``: the machine."""

    width: int = Field(ge=1)
    height: int = Field(ge=1)
    spp: int = Field(ge=1)
    source: str
    repeats: int = Field(ge=1)
    warmup: int = Field(1, ge=0)
    threads: int | None = None
    host: str = ""


class MethodTiming(StrictModel):
    """One method's timing in seconds per megapixel: ``median``, first and third quartiles
    ``q1``/``q3`` of ``runs`` timed runs (all 0 for an untimed method, the noisy input)."""

    median: float = Field(ge=0.0)
    q1: float = Field(ge=0.0)
    q3: float = Field(ge=0.0)
    runs: int = Field(ge=0)


class TrainingSummary(StrictModel):
    """How a model's training went: the steps it planned and did, and what ended it ('steps',
    'time_budget' or 'early_stopping')."""

    steps_planned: int | None = Field(None, ge=0)
    steps_done: int | None = Field(None, ge=0)
    stopped_by: str | None = None
    feature_set: str = "full"
    init_from: str | None = Field(None, description="checkpoint it was fine-tuned from")

    @property
    def stopped_early(self) -> bool:
        return self.stopped_by not in (None, "steps")

    def describe(self, method: str) -> str:
        """One line for the report when training ended before its planned steps."""
        return (f"{method}: training stopped by {str(self.stopped_by).replace('_', ' ')} after {self.steps_done} of "
                f"{self.steps_planned} steps (the model is the best validated one by then)")


class MethodInfo(StrictModel):
    """One method under evaluation. ``family``: input | baseline | oidn | model; ``device``: where
    it ran (and was timed); ``source``: checkpoint path of a model; ``params`` and
    ``flops_per_mpx`` (convolution FLOPs per megapixel, 2 per multiply-add) for models;
    ``same_as``: other modes whose outputs were identical to this one's on every input (to float
    tolerance), reported once under this name."""

    name: str
    family: str
    device: str
    source: str | None = None
    params: int | None = Field(None, ge=0)
    flops_per_mpx: float | None = Field(None, ge=0.0)
    same_as: list[str] = Field(default_factory=list)
    training: TrainingSummary | None = Field(None, description="models only: how their training went")
    stock: str | None = Field(None, description="a fine-tuned OIDN network: the stock OIDN mode that runs the "
                                                "network it started from (the same network, inputs and speed)")

    @property
    def label(self) -> str:
        """``name``, or ``name = other = ...`` for a method standing for identical modes."""
        return " = ".join([self.name, *self.same_as])


class ItemInfo(StrictModel):
    """One evaluated item: its split ('test', 'validation'; held-out items are 'test' items of a
    scene the dataset never trains, validates or tests on), scene and reference. ``noise_floor``
    is the reference's own estimated relMSE against the converged image; ``floor_source`` says
    how it was estimated (the adaptive reference's estimate, or the item's half buffers at the
    top rung scaled by spp to the reference's)."""

    index: int
    scene: str
    split: str
    held_out: bool = False
    store: str = Field(description="dataset store holding the item")
    reference_spp: int | None = None
    noise_floor: float = Field(ge=0.0)
    floor_source: str


class PairedComparison(StrictModel):
    """A method against ``reference`` (the best stock OIDN mode of the cell) on the same items
    and tiles: ``diff`` = mean relMSE difference (method - reference; negative: the method is
    better), ``ratio`` = ratio of the mean relMSEs, each with a bootstrap 95% interval (items
    resampled, then tiles within them; seeded). ``call``: ``win``/``loss`` only where the
    difference's interval excludes zero, else ``tie``; ``at floor`` where the cell is at the
    reference floor (neither win nor loss); ``reference`` for the reference itself."""

    reference: str
    diff: float
    diff_ci95: tuple[float, float]
    ratio: float
    ratio_ci95: tuple[float, float]
    call: Call


class ResultRow(StrictModel):
    """One method on one scene (or ``ALL_SCENES``: every test scene's items pooled) at one total
    spp, averaged over ``n_items`` items. ``relmse_min``/``relmse_max``: over those items;
    ``relmse_ci90``: bootstrap 90% interval of the mean relMSE (percentile method, None for one
    item). ``noise_floor``: mean reference noise floor of the items; ``relmse_corrected``: the
    mean floor-corrected relMSE (each pixel's reference error, estimated from independent halves,
    taken out: ``pipeline.score.floor``); ``at_floor``: ``noise_floor`` is above
    ``FLOOR_FRACTION`` of the best corrected relMSE of the (scene, spp), so no call is made in it.
    ``worse_than_noisy``: the relMSE is above the noisy input's in the same cell (a failure,
    flagged everywhere). ``paired``: against the cell's best stock OIDN mode (None without one).
    ``seconds_per_mpx``: the method's median timing, ``seconds_iqr`` its quartiles
    (``TimingSettings``; 0 for the noisy input). ``nonfinite_values`` counts NaN/inf output
    values (pixels x channels, summed over items) and ``nonfinite_items`` the items with any;
    their metrics are computed with the non-finite values replaced by 0, so such a row is
    flagged, never silently clean.
    ``bias_relmse`` and ``variance_relmse`` split a kernel-predicting model's error: its kernels
    applied to the reference give the bias (kernels * reference - reference), the rest is
    variance (output - kernels * reference); None for other methods."""

    method: str
    scene: str
    held_out: bool = False
    spp: int = Field(ge=1)
    relmse: float
    relmse_min: float
    relmse_max: float
    relmse_ci90: tuple[float, float] | None = None
    noise_floor: float = Field(0.0, ge=0.0)
    relmse_corrected: float | None = None
    at_floor: bool = False
    worse_than_noisy: bool = False
    paired: PairedComparison | None = None
    mse: float
    mape: float
    ssim: float
    psnr: float
    flip: float
    seconds_per_mpx: float
    seconds_iqr: tuple[float, float] | None = None
    n_items: int = Field(1, ge=1)
    nonfinite_values: int = Field(0, ge=0)
    nonfinite_items: int = Field(0, ge=0)
    bias_relmse: float | None = None
    variance_relmse: float | None = None


class ItemResultRow(StrictModel):
    """One method on one item at one total spp (the numbers ``ResultRow`` averages; fields as
    there). ``tiles``: relMSE per tile of a fixed grid over the item (the paired comparison's
    units; in memory only, not written)."""

    method: str
    item: int
    scene: str
    held_out: bool = False
    spp: int = Field(ge=1)
    relmse: float
    relmse_corrected: float | None = None
    mse: float
    mape: float
    ssim: float
    psnr: float
    flip: float
    nonfinite: int = Field(0, ge=0)
    tiles: list[float] | None = Field(None, exclude=True)
    bias_relmse: float | None = None
    variance_relmse: float | None = None


class StressCaseInfo(StrictModel):
    """One case of the stability suite: a real rendered item, corrupted or re-rendered."""

    name: str
    description: str
    spp: int = Field(ge=1, description="total spp of the noisy input")


class StabilityRow(StrictModel):
    """One method on one stress case. ``verdict``: ``ok``; ``degraded`` (relMSE above the noisy
    input's on the case, ``input_relmse``; or above ``NORMAL_FACTOR`` x the method's own mean
    relMSE on normal items at the case's spp, ``normal_relmse``; or a black/constant output where
    the reference is not); ``non-finite`` (NaN/inf in the output; ``relmse`` is computed with them
    replaced by 0); ``not applicable`` (the method cannot take this input; not run); ``crashed``
    (it raised, or returned a wrong shape). ``detail``: why, in one line (the error of a crash)."""

    method: str
    case: str
    verdict: Verdict
    detail: str | None = None
    relmse: float | None = None
    input_relmse: float | None = None
    normal_relmse: float | None = None
    nonfinite: int = Field(0, ge=0)

    @property
    def failed(self) -> bool:
        return self.verdict in FAILURES


class ModelSelectionRow(StrictModel):
    """One model of the size sweep on one scene (or ``ALL_SCENES``): its grid point, size,
    validation relMSE (mean over the scene's validation items and total spps; what the rule
    selects on), whether the rule chose it (the smallest model by FLOPs within the tolerance of
    the scene's best), and its test relMSE (reported, never selected on; None without test
    items of the scene)."""

    scene: str
    model: str
    blocks: int
    channels: int
    kernel_size: int
    params: int = Field(ge=0)
    flops_per_mpx: float = Field(ge=0.0)
    val_relmse: float
    test_relmse: float | None = None
    chosen: bool = False


class ModelChoiceRow(StrictModel):
    """One of the report's trained models on one scene (or ``ALL_SCENES``): its validation relMSE
    (mean over the scene's validation items and total spps; what the rule selects on), its time
    (seconds per megapixel, median of the report's timing, in the engine that runs it), whether
    the rule chose it (the fastest model within the tolerance of the scene's best validation
    relMSE) and its test relMSE (reported, never selected on; None without test items of the
    scene)."""

    scene: str
    model: str
    val_relmse: float
    s_per_mpx: float = Field(ge=0.0)
    test_relmse: float | None = None
    chosen: bool = False


class EvaluationReport(StrictModel):
    store: str
    model: str | None = Field(None, description="checkpoint of the run's model (the first of ``models``)")
    models: dict[str, str] = Field(default_factory=dict, description="model method name -> checkpoint path")
    variant: str
    items: list[ItemInfo] = Field(description="every reported item (test and held-out), with its split")
    selection_items: list[int] = Field(default_factory=list,
                                       description="validation items the model-size sweep selected on")
    host: str = Field("", description="CPU (and GPU) of the machine the timings come from")
    metrics: MetricSettings | None = None
    timing: TimingSettings | None = None
    timings: dict[str, MethodTiming] = Field(default_factory=dict, description="method -> its timing")
    methods: list[MethodInfo] = Field(default_factory=list)
    results: list[ResultRow]
    per_item: list[ItemResultRow] = Field(default_factory=list)
    stress_cases: list[StressCaseInfo] = Field(default_factory=list)
    stability: list[StabilityRow] = Field(default_factory=list)
    selection_tolerance: float | None = Field(None, description="relative tolerance of the model selection")
    model_selection: list[ModelSelectionRow] = Field(default_factory=list, description="the learning-speed "
                                                     "study: from-scratch models of each size, equal steps")
    choice_tolerance: float | None = Field(None, description="relative tolerance of the choice among trained models")
    model_choice: list[ModelChoiceRow] = Field(default_factory=list, description="per scene, the fastest trained "
                                               "model within choice_tolerance of the best on validation items")
    notes: list[str] = Field(default_factory=list, description="what a reader must know (fallbacks taken)")
    failures: list[str] = Field(default_factory=list,
                                description="every failure, one line each: a method worse than the noisy input "
                                            "in a cell, a stress case it failed")


class NightSummary(StrictModel):
    """One method at one total spp on one night, over every test scene."""

    method: str
    spp: int
    relmse: float
    ssim: float
    flip: float
    seconds_per_mpx: float


class Night(StrictModel):
    """One nightly evaluation: its date (ISO), report files relative to the history directory,
    summary numbers and the count of stability cells of denoisers (not the input) not ``ok``."""

    date: str
    report_json: str
    report_html: str | None = None
    summary: list[NightSummary]
    stability_failures: int = 0
    stability_cells: int = 0


class History(StrictModel):
    kind: str = "evaluation_history"
    nights: list[Night] = Field(default_factory=list)
