"""The building blocks of the scenario schema: a strict pydantic base model and the bounded
quantities (with their units) that the schema's models are made of."""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidatorFunctionWrapHandler,
    WrapValidator,
)
from pydantic_core import PydanticCustomError, PydanticKnownError

NAME = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"  # a results folder's name (a scenario's, a study's, a flight's)


def name_from_stem(stem: str, fallback: str) -> str:
    """A file's stem as a name where it is one (:data:`NAME`), else ``fallback``."""
    return stem if re.match(NAME, stem) else fallback


Course = Annotated[float, Field(ge=-180.0, le=360.0, description="degrees from north, clockwise")]


Elevation = Annotated[float, Field(gt=-90.0, lt=90.0, description="degrees above the horizontal plane")]


Positive = Annotated[float, Field(gt=0.0)]


# Upper bounds keep every product and square in the filter finite: far past any radar, well
# short of float overflow (a sigma of 1e200 squares to inf).
Distance = Annotated[float, Field(gt=0.0, le=1e8)]  # 100 000 km


Speed = Annotated[float, Field(gt=0.0, le=1e5)]


Rate = Annotated[float, Field(ge=-1e5, le=1e5)]


Coordinate = Annotated[float, Field(ge=-1e9, le=1e9)]


LargeSigma = Annotated[float, Field(gt=0.0, le=1e7)]


AngleSigma = Annotated[float, Field(gt=0.0, le=180.0)]


class StrictModel(BaseModel):
    """Strict, closed, immutable: no silent type coercion, no unknown keys, no NaN or inf."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


# Errors that say a union's member does not take the value's type at all (not that it broke a bound).
TYPE_MISMATCHES = frozenset(
    {"literal_error", "is_instance_of", "model_type", "model_attributes_type", "union_tag_invalid"}
)


def is_type_mismatch(kind: str) -> bool:
    return kind.endswith("_type") or kind in TYPE_MISMATCHES


def one_error(expected: str) -> WrapValidator:
    """A scalar union's failure as one error at its field, not one per member (each under a tag
    such as ``constrained-float`` or ``literal['estimated']``): the member that takes the
    value's type and its bound (``expected >= 0``), else ``expected`` (``a number or 'estimated'``)."""

    def validate(value: Any, handler: ValidatorFunctionWrapHandler) -> Any:
        try:
            return handler(value)
        except ValidationError as exc:
            errors = exc.errors()
        bound = next((err for err in errors if not is_type_mismatch(err["type"])), None)
        if bound is None:
            raise PydanticCustomError("union_type", f"Input should be {expected}") from None
        if bound["type"] == "value_error":
            raise PydanticCustomError("value_error", str(bound["msg"])) from None
        raise PydanticKnownError(bound["type"], bound.get("ctx")) from None  # type: ignore[arg-type]

    return WrapValidator(validate)


def _a_whole_number(value: Any) -> Any:
    """``1`` as written, not ``true`` or ``1.0`` (which equal 1 and would pass a Literal)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise PydanticCustomError("schema_version", "expected 1 (the whole number)")
    return value


SchemaVersion = Annotated[Literal[1], BeforeValidator(_a_whole_number)]
