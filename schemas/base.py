"""Shared base model: unknown keys are errors (a typo must never pass silently)."""
from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class StrictModel(BaseModel):
    """Base for every spec/config model: extra keys forbidden, assignments validated."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)
