"""Shared base model: unknown keys are errors (a typo must never pass silently), every float is
finite (NaN and +-Inf are refused wherever a model takes a number, nested lists included) and a
boolean is never taken for a number (``train_count: true`` is an error, not one item)."""
from __future__ import annotations

from typing import Any, get_args

from pydantic import BaseModel, ConfigDict, model_validator


def _takes_bool(annotation: Any) -> bool:
    """Whether a field of this annotation may hold a boolean (bool or Any anywhere in it)."""
    return annotation is bool or annotation is Any or any(_takes_bool(a) for a in get_args(annotation))


def _holds_bool(value: Any) -> bool:
    return isinstance(value, bool) or (isinstance(value, list | tuple) and any(_holds_bool(v) for v in value))


class StrictModel(BaseModel):
    """Base for every spec/config model: extra keys forbidden, assignments validated, floats
    finite, no booleans where numbers (or strings) belong."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_for_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for name, field in cls.model_fields.items():
                key = field.alias or name
                if key in data and _holds_bool(data[key]) and not _takes_bool(field.annotation):
                    raise ValueError(f"{key}: {data[key]!r} holds a boolean, which is not a number (or a name); "
                                     "write the value itself")
        return data
