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
    size: int = Field(32, ge=8, le=512, description="patch side in pixels")
    per_item: int = Field(32, ge=1, description="patches per training item and ladder rung")
    seed: int = Field(0, ge=0)


class TrainingConfig(StrictModel):
    kernel_size: int = Field(5, ge=3, le=41)
    blocks: int = Field(2, ge=1, le=32, description="residual blocks")
    channels: int = Field(32, ge=4, le=512)
    steps: int = Field(400, ge=1)
    time_budget_s: float | None = Field(None, gt=0, description="stop after this many seconds")
    batch_size: int = Field(16, ge=1)
    learning_rate: float = Field(1e-3, gt=0)
    device: Literal["auto", "cpu", "cuda"] = "auto"
    seed: int = Field(0, ge=0)

    @model_validator(mode="after")
    def _odd_kernel(self) -> "TrainingConfig":
        if self.kernel_size % 2 == 0:
            raise ValueError(f"kernel_size must be odd (got {self.kernel_size}); use e.g. 5 or 7")
        return self


class EvaluationConfig(StrictModel):
    strip_spp: int | None = Field(None, description="total spp shown in image strips (default: lowest)")
    timing_repeats: int = Field(3, ge=1)


class RunConfig(StrictModel):
    kind: Literal["run_config"] = "run_config"
    name: str = Field("run", pattern=r"^[A-Za-z0-9_.-]+$")
    work_dir: str = Field("runs", description="outputs go to WORK_DIR/NAME/")
    dataset: DatasetConfig
    patches: PatchConfig = PatchConfig()
    training: TrainingConfig = TrainingConfig()
    evaluation: EvaluationConfig = EvaluationConfig()
