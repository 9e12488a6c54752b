"""The canonical take JSON: toonface's lossless interchange of curves.

``take.json``::

    {"format": "toonface-take", "version": 1,
     "fps": 60.0, "rig": "arkit", "meta": {"source": "...", "filled_frames": 1},
     "curves": [{"name": "jawOpen",
                 "keys": [{"time": 0.0, "value": 0.12, "interpolation": "bezier",
                           "in_slope": 0.0, "out_slope": 0.01,
                           "in_weight": 0.3333333333333333, "out_weight": 0.3333333333333333,
                           "tangent_type": "auto_clamped", "breakdown": false}]}]}

Times are frames at ``fps``; slopes are value units per frame; a weight is
the handle's length in time as a fraction of the neighbouring interval
(1/3 = non-weighted).  The field meanings are those of
:class:`curves.model.Key`.  Floats are written with Python's shortest
round-trip repr, so a write/read cycle is bit-exact.

The JSON Schema ``take.schema.json`` beside this module is generated from
these models (``python -m data_schema.take`` rewrites it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from data_schema._export import schema_document, write_schema_document

FORMAT_NAME = "toonface-take"
FORMAT_VERSION = 1
SCHEMA_PATH = Path(__file__).with_name("take.schema.json")

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Weight = Annotated[float, Field(allow_inf_nan=False, ge=0.0)]


class KeyModel(BaseModel):
    """One key; see :class:`curves.model.Key`."""

    model_config = ConfigDict(extra="forbid", strict=True)

    time: FiniteFloat
    value: FiniteFloat
    interpolation: Literal["constant", "linear", "bezier"] = "bezier"
    in_slope: FiniteFloat = 0.0
    out_slope: FiniteFloat = 0.0
    in_weight: Weight = 1.0 / 3.0
    out_weight: Weight = 1.0 / 3.0
    tangent_type: str = "auto_clamped"
    breakdown: bool = False


class CurveModel(BaseModel):
    """A named channel; key times must increase strictly."""

    model_config = ConfigDict(extra="forbid", strict=True)

    name: str = Field(min_length=1)
    keys: list[KeyModel]

    @field_validator("keys")
    @classmethod
    def _increasing(cls, keys: list[KeyModel]) -> list[KeyModel]:
        for i in range(1, len(keys)):
            if not keys[i].time > keys[i - 1].time:
                raise ValueError(
                    f"key {i} at time {keys[i].time:g} does not come after key {i - 1} "
                    f"at time {keys[i - 1].time:g} (key times must increase)"
                )
        return keys


class TakeModel(BaseModel):
    """A take: curves sharing one frame rate."""

    model_config = ConfigDict(extra="forbid", strict=True)

    format: Literal["toonface-take"] = FORMAT_NAME
    version: Literal[1] = FORMAT_VERSION
    fps: Annotated[float, Field(allow_inf_nan=False, gt=0.0)]
    rig: str = "arkit"
    meta: dict[str, Any] = Field(default_factory=dict)
    curves: list[CurveModel]

    @field_validator("curves")
    @classmethod
    def _unique_names(cls, curves: list[CurveModel]) -> list[CurveModel]:
        seen: set[str] = set()
        for c in curves:
            if c.name in seen:
                raise ValueError(f"channel {c.name!r} appears twice")
            seen.add(c.name)
        return curves


def take_json_schema() -> dict[str, Any]:
    """The JSON Schema of the canonical take file."""
    return schema_document(TakeModel, "take.schema.json", by_alias=False)


def write_json_schema(path: str | Path = SCHEMA_PATH) -> Path:
    """Write :func:`take_json_schema` to ``path`` (default: beside this module)."""
    return write_schema_document(take_json_schema(), path)


if __name__ == "__main__":
    print(write_json_schema())
