"""Pydantic models: the only vocabulary shared by stages, services and other tools."""
from schemas.perturbation import CameraSample, MaterialSample, Perturbation
from schemas.render import RenderSettings
from schemas.report import EvaluationReport, ResultRow
from schemas.run import DatasetConfig, EvaluationConfig, PatchConfig, RunConfig, TrainingConfig
from schemas.spec import Box, MaterialSlot, PerturbationSpace, Range

__all__ = [
    "Box", "CameraSample", "DatasetConfig", "EvaluationConfig", "EvaluationReport", "MaterialSample",
    "MaterialSlot", "PatchConfig", "Perturbation", "PerturbationSpace", "Range", "RenderSettings",
    "ResultRow", "RunConfig", "TrainingConfig",
]
