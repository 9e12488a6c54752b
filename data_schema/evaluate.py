"""What ``toonface evaluate --json`` prints: every output measured against the mocap and a library.

::

    {"schema": "toonface.evaluate/1",
     "mocap": {"file": "take.csv", "keys": 20069, "channels": 61, "frames": 329, "jitter": 0.004},
     "library": {"files": [...], "takes": 2, "curves": 118, "keys": 13576,
                 "features": {"hold": 0.35, "whole_frame": 1.0, "flat_extreme": 1.0, ...}},
     "results": [{"name": "styled.json", "method": "distance", "keys": 1510, "reduction": 0.92,
                  "rms": 0.03, "max_dev": 0.27, "coverage": 0.71, "style_distance": 0.31,
                  "lr_asymmetry": 0.12, "jitter": 0.001,
                  "channels": {"jawOpen": {...the same fields, plus "range"...}}}]}

``coverage`` is the fraction of mocap frames inside matched segments (null
for an output that records none: the baselines, and formats without meta);
``style_distance`` is :func:`stylize.style.style_distance` to the library;
``lr_asymmetry`` is the largest ``max_t |left(t) - right(t)|`` of an ARKit
left/right pair beyond the mocap's own (0 when the output is as symmetric);
``jitter`` is the RMS second difference of the curve sampled at every frame
(channel units per frame squared).  The JSON Schema ``evaluate.schema.json``
beside this module is generated from these models (``python -m data_schema.evaluate``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from data_schema._export import schema_document, write_schema_document

SCHEMA_NAME = "toonface.evaluate/1"
SCHEMA_PATH = Path(__file__).with_name("evaluate.schema.json")

NonNeg = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Fraction = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
_STRICT = ConfigDict(extra="forbid")


class Measures(BaseModel):
    """The measures of one output, or of one of its channels."""

    model_config = _STRICT

    keys: int = Field(ge=0, description="keys of the output")
    reduction: float = Field(le=1.0, allow_inf_nan=False, description="1 - keys / mocap keys")
    rms: NonNeg = Field(description="RMS deviation from the mocap at every mocap key (channel units)")
    max_dev: NonNeg = Field(description="largest absolute deviation from the mocap")
    coverage: Fraction | None = Field(description="fraction of mocap frames inside matched segments")
    style_distance: Fraction = Field(description="style distance to the library (0 = the library's own)")
    lr_asymmetry: NonNeg = Field(description="largest left/right difference beyond the mocap's own")
    jitter: NonNeg = Field(description="RMS second difference per frame (channel units / frame^2)")


class ChannelMeasures(Measures):
    range: NonNeg = Field(description="the mocap channel's range (max - min)")


class Result(Measures):
    name: str = Field(description="the output file")
    method: str | None = Field(description="the method that made it, if the file says")
    channels: dict[str, ChannelMeasures]


class MocapSummary(BaseModel):
    model_config = _STRICT

    file: str
    keys: int = Field(ge=0)
    channels: int = Field(ge=0)
    frames: int = Field(ge=0)
    jitter: NonNeg


class LibrarySummary(BaseModel):
    model_config = _STRICT

    files: list[str]
    takes: int = Field(ge=1)
    curves: int = Field(ge=1)
    keys: int = Field(ge=1)
    features: dict[str, float | None] = Field(description="fractions of the 0/1 style features")


class Evaluation(BaseModel):
    """Every output of one ``toonface evaluate`` call."""

    model_config = _STRICT

    schema_: Literal["toonface.evaluate/1"] = Field(SCHEMA_NAME, alias="schema")
    mocap: MocapSummary
    library: LibrarySummary
    results: list[Result]

    def to_json(self) -> str:
        return json.dumps(self.model_dump(by_alias=True, mode="json"), indent=1) + "\n"


def evaluate_json_schema() -> dict[str, Any]:
    """The JSON Schema of :class:`Evaluation`."""
    return schema_document(Evaluation, "evaluate.schema.json", by_alias=True)


if __name__ == "__main__":
    print(write_schema_document(evaluate_json_schema(), SCHEMA_PATH))
