"""The building blocks of the scenario schema: a strict pydantic base model and the bounded
quantities (with their units) that the schema's models are made of."""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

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
