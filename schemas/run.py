"""Run configuration: dataset, patches, training and evaluation sections of one pipeline run."""
from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from schemas.base import StrictModel
from schemas.render import RenderSettings
from schemas.spec import PerturbationSpace


class DatasetConfig(StrictModel):
    """Items 0..train_count-1 are training items (NFOR/path-traced references at
    ``render.reference_spp``); the following ``validation_count`` are held out for evaluation."""

    space: PerturbationSpace | str = Field(description="inline space, or path to a space YAML/JSON")
    render: RenderSettings = RenderSettings()
    train_count: int = Field(6, ge=1)
    validation_count: int = Field(2, ge=1)


class PatchConfig(StrictModel):
    """Per item and total spp: ``per_item`` patches, a ``uniform_fraction`` of them placed uniformly
    at random and the rest by dart throwing on an importance map (colour noise, feature noise
    and edges), each then augmented (colour/normal permutation, mirroring, optional rotation)."""

    size: int = Field(32, ge=8, le=512, description="patch side in pixels")
    per_item: int = Field(32, ge=1, description="patches per training item and ladder rung")
    seed: int = Field(0, ge=0)
    uniform_fraction: float = Field(0.25, ge=0, le=1,
                                    description="share of patches placed uniformly (1: no importance sampling)")
    spacing: float = Field(0.5, ge=0, le=2, description="minimum distance between importance-sampled patch "
                                                       "origins of one image, in patch sides (relaxed when crowded)")
    rotate: bool = Field(False, description="also rotate patches by random multiples of 90 degrees")


Loss = Literal["mse", "relmse", "l1", "mape", "ssim", "msssim"]


class TrainingConfig(StrictModel):
    """One configurable denoiser family (seed ch. 4, 5, 7) and how to train it."""

    color_features: Literal["log", "gamma", "decomposed"] = Field(
        "log", description="colour pre-processing: log(1+c), c^(1/2.2), or [clamp(c, 0, 1), log(max(c, 1))]")
    normalization: Literal["standardize", "zca"] = Field("standardize", description="per-feature or ZCA whitening")
    backbone: Literal["blocks", "unet"] = Field("blocks", description="m x n block network or OIDN-style U-Net")
    block: Literal["basic", "bottleneck"] = Field(
        "basic", description="two 3x3 convs, or the seed's C -> C/2 -> C/2 -> C/2 -> C block")
    residual: bool = Field(True, description="blocks add their input to their output")
    blocks: int = Field(2, ge=1, le=32, description="unique blocks per multi-block (n)")
    repeats: int = Field(1, ge=1, le=16, description="passes through the multi-block, sharing weights (m)")
    channels: int = Field(32, ge=4, le=512, description="features per pixel (U-Net: of its first level)")
    reconstruction: Literal["kernel", "direct"] = "kernel"
    kernel_size: int = Field(5, ge=3, le=41)
    kernel_norm: Literal["softmax", "l2", "sum"] = "softmax"
    factorize: bool = Field(False, description="denoise albedo and irradiance separately, multiply")
    albedo_kernel_size: int = Field(5, ge=3, le=41, description="kernel size for the albedo factor")
    scales: int = Field(1, ge=1, le=4, description="image scales, each halving the resolution")
    multiscale: Literal["sequential", "parallel"] = "sequential"
    loss: Loss = "mape"
    finetune_loss: Loss | None = Field(None, description="loss of a fine-tuning phase after pre-training")
    finetune_steps: int = Field(0, ge=0, description="steps of the fine-tuning phase (after ``steps``)")
    finetune_lr_scale: float = Field(0.1, gt=0, le=1, description="fine-tuning learning rate / learning_rate")
    steps: int = Field(400, ge=1, description="pre-training steps")
    time_budget_s: float | None = Field(None, gt=0, description="stop after this many seconds")
    batch_size: int = Field(16, ge=1)
    learning_rate: float = Field(1e-3, gt=0)
    lr_schedule: Literal["cosine", "step"] = Field(
        "cosine", description="per phase: cosine to 0 over its progress, or x lr_decay every lr_decay_steps")
    lr_decay: float = Field(0.5, gt=0, le=1)
    lr_decay_steps: int = Field(200, ge=1)
    checkpoint_every: int = Field(100, ge=0, description="steps between resumable checkpoints (0: only at the end)")
    validate_every: int = Field(0, ge=0, description="steps between validations (0: only at the end)")
    early_stopping_patience: int | None = Field(
        None, ge=1, description="stop after this many validations without a new best relMSE")
    device: Literal["auto", "cpu", "cuda"] = "auto"
    seed: int = Field(0, ge=0)

    @model_validator(mode="after")
    def _consistent(self) -> TrainingConfig:
        for name in ("kernel_size", "albedo_kernel_size"):
            if getattr(self, name) % 2 == 0:
                raise ValueError(f"{name} must be odd (got {getattr(self, name)}); use e.g. 5 or 7")
        if self.block == "bottleneck" and self.channels % 2:
            raise ValueError(f"the bottleneck block halves channels; channels must be even (got {self.channels})")
        if (self.finetune_loss is None) != (self.finetune_steps == 0):
            raise ValueError("set finetune_loss and finetune_steps > 0 together (or neither)")
        return self

    @property
    def total_steps(self) -> int:
        """Pre-training plus fine-tuning steps."""
        return self.steps + self.finetune_steps


class ModelSpec(StrictModel):
    """A trained checkpoint to evaluate, under its method name."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    path: str


class FlipConfig(StrictModel):
    """HDR-FLIP with a fixed exposure range (stops), so scores compare across images and nights."""

    start_exposure: float = -1.0
    stop_exposure: float = 3.5
    exposures: int = Field(5, ge=2)
    ppd: float = Field(67.0, gt=0, description="pixels per degree of visual angle")

    @model_validator(mode="after")
    def _ordered(self) -> FlipConfig:
        if self.start_exposure > self.stop_exposure:
            raise ValueError(f"start_exposure ({self.start_exposure}) must be <= stop_exposure ({self.stop_exposure})")
        return self


class StabilityConfig(StrictModel):
    """The stress suite: the first validation item, corrupted with seeded faults, plus one item
    rendered from a scene (or, with one built-in scene, an appearance) held out of training."""

    enabled: bool = True
    spp: int = Field(8, ge=2, description="total spp of the corrupted inputs (nearest available is used)")
    seed: int = Field(0, ge=0)
    held_out_space: str | None = Field(
        None, description="perturbation space (YAML/JSON) of the held-out scene; default: another built-in "
                          "scene, else the training space with every material metal")
    held_out_reference_spp: int = Field(256, ge=1)


class ModelSweepConfig(StrictModel):
    """Models of every (blocks, channels, kernel size) in the grid, trained on the run's patches with
    the run's training settings but ``steps``; per scene the smallest (FLOPs) within ``tolerance``
    of the best validation relMSE is chosen."""

    enabled: bool = False
    blocks: list[int] = Field([1, 2], min_length=1)
    channels: list[int] = Field([8, 16], min_length=1)
    kernel_sizes: list[int] = Field([3, 5], min_length=1)
    steps: int = Field(100, ge=1)
    tolerance: float = Field(0.02, ge=0)


class EvaluationConfig(StrictModel):
    strip_spp: int | None = Field(None, description="total spp shown in image strips (default: every spp)")
    timing_repeats: int = Field(3, ge=1, description="timed runs per input, after one warm-up per method")
    timing_budget_s: float = Field(1.0, ge=0, description="stop timing an input after this many seconds "
                                                          "(at least one timed run)")
    methods: list[str] = Field(["*", "!nfor"], min_length=1,
                               description="glob patterns of method names (models included), in order; '!' "
                                           "excludes; default: all but NFOR (seconds per 64x64 image on a CPU)")
    models: list[ModelSpec] = Field(default_factory=list,
                                    description="checkpoints to evaluate; default: the run's model as 'kpcn'")
    device: Literal["auto", "cpu", "cuda"] = Field("cpu", description="where models run (and are timed)")
    threads: int | None = Field(1, ge=1, description="torch and OIDN CPU threads while evaluating (None: "
                                                   "unchanged); 1 is as fast at evaluation sizes and immune "
                                                   "to a loaded, shared CPU")
    trim: float = Field(0.001, ge=0, lt=0.5, description="fraction of per-pixel errors dropped at each end")
    flip: FlipConfig = FlipConfig()
    crop_size: int = Field(32, ge=8, description="side of the image crops in the report")
    stability: StabilityConfig = StabilityConfig()
    model_sweep: ModelSweepConfig = ModelSweepConfig()


class RunConfig(StrictModel):
    kind: Literal["run_config"] = "run_config"
    name: str = Field("run", pattern=r"^[A-Za-z0-9_.-]+$")
    work_dir: str = Field("runs", description="outputs go to WORK_DIR/NAME/")
    dataset: DatasetConfig
    patches: PatchConfig = PatchConfig()
    training: TrainingConfig = TrainingConfig()
    evaluation: EvaluationConfig = EvaluationConfig()
