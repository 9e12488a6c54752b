"""The clip properties file: what a model observer sees of each clip (``clips/properties.json``).

::

    {"schema": "toonface.clip_properties/1",
     "library": "the Noto faces (98 takes)",
     "clips": [{"clip_id": "anger-distance-1", "condition": "distance", "emotion": "anger",
                "example": 1, "sha256": "...",
                "properties": {"style_distance": 0.33, "rms_to_mocap": 0.012, "log_jitter": -4.1,
                               "range": 0.41, "lr_asymmetry": 0.05, "holds": 0.12,
                               "motion_energy": 0.004}}]}

Every property is measured on the clip itself (``protocol/clip_properties.py``
writes the file; the measures are those of ``toonface evaluate``,
:mod:`stylize.evaluate`), over the clip's stylized channels:

- ``style_distance``: the style distance of the clip's curves to the artist
  library (:func:`stylize.style.style_distance`; 0 = the library's own key
  statistics, 1 = nothing alike);
- ``rms_to_mocap``: RMS difference, per frame, from the mocap take the clip
  was made from (null for a clip without one: the artist clips);
- ``log_jitter``: log10 of the RMS second difference per frame (jitter spans
  orders of magnitude between keyed curves and dense mocap, so its log is the
  scale on which equal steps look alike);
- ``range``: the mean over channels of each curve's range (max - min);
- ``lr_asymmetry``: the mean over the ARKit left/right pairs of ``max_t |L - R|``;
- ``holds``: the fraction of the clip's key intervals that hold (the
  ``hold`` feature of :mod:`stylize.style`);
- ``motion_energy``: from the rendered frames, the mean absolute grey-level
  change between consecutive frames (0..1 per pixel and frame).

``sha256`` is the MP4's (the clip manifest's), so a properties file of other
clips is refused.  The JSON Schema ``clip_properties.schema.json`` beside this
module is generated from these models (``python -m data_schema.clip_properties``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from data_schema._export import schema_document, write_schema_document
from data_schema._load import load_json_model
from data_schema.clips import CLIP_ID_PATTERN, unique_clip_ids

__all__ = [
    "PROPERTY_NAMES",
    "ClipProperties",
    "PropertiesFile",
    "load_properties",
    "properties_json_schema",
]

SCHEMA_NAME = "toonface.clip_properties/1"
SCHEMA_PATH = Path(__file__).with_name("clip_properties.schema.json")

#: every property a model observer can be given (the keys of ``properties``)
PROPERTY_NAMES: tuple[str, ...] = (
    "style_distance",
    "rms_to_mocap",
    "log_jitter",
    "range",
    "lr_asymmetry",
    "holds",
    "motion_energy",
)

_STRICT = ConfigDict(extra="forbid")


class ClipProperties(BaseModel):
    """The measured properties of one clip."""

    model_config = _STRICT

    clip_id: str = Field(pattern=CLIP_ID_PATTERN)
    condition: str
    emotion: str
    example: int = Field(ge=1)
    sha256: str | None = Field(default=None, pattern=r"^[0-9a-f]{64}$", description="the clip file's")
    properties: dict[str, float | None] = Field(
        description="property -> value (null: not measurable, e.g. rms_to_mocap of an artist clip)"
    )

    @field_validator("properties")
    @classmethod
    def _known(cls, props: dict[str, float | None]) -> dict[str, float | None]:
        for name, value in props.items():
            if name not in PROPERTY_NAMES:
                raise ValueError(f"unknown property {name!r} (known: {', '.join(PROPERTY_NAMES)})")
            if value is not None and value != value:
                raise ValueError(f"property {name!r} is NaN")
        return props


class PropertiesFile(BaseModel):
    """Every clip's properties (one file per clip manifest)."""

    model_config = _STRICT

    schema_: Literal["toonface.clip_properties/1"] = Field(SCHEMA_NAME, alias="schema")
    library: str = Field(default="", description="what the style distance was measured against")
    clips: list[ClipProperties]

    @field_validator("clips")
    @classmethod
    def _unique_ids(cls, clips: list[ClipProperties]) -> list[ClipProperties]:
        return unique_clip_ids(clips)

    def to_json(self) -> str:
        return json.dumps(self.model_dump(by_alias=True, mode="json"), indent=1) + "\n"

    def by_id(self) -> dict[str, ClipProperties]:
        return {c.clip_id: c for c in self.clips}


def load_properties(path: str | Path) -> PropertiesFile:
    """Read and validate a properties file (one-line ToonfaceError naming the file otherwise)."""
    return load_json_model(Path(path), PropertiesFile, "clip properties file")


def properties_json_schema() -> dict[str, Any]:
    """The JSON Schema of :class:`PropertiesFile`."""
    return schema_document(PropertiesFile, "clip_properties.schema.json", by_alias=True)


if __name__ == "__main__":
    print(write_schema_document(properties_json_schema(), SCHEMA_PATH))
