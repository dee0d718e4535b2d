"""Shared base model: unknown keys are errors (a typo must never pass silently) and every float
is finite (NaN and +-Inf are refused wherever a model takes a number, nested lists included)."""
from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class StrictModel(BaseModel):
    """Base for every spec/config model: extra keys forbidden, assignments validated, floats finite."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)
