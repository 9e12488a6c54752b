"""The stimulus manifest: what `toonface render clips` reads.

``stimuli.json``::

    {"schema": "toonface.stimuli/1",
     "render": {"engine": "workbench", "width": 640, "height": 480,
                "samples": 16, "fps": 30.0},
     "clips": [{"clip_id": "anger-distance-1", "take": "takes/anger-distance-1.json",
                "rig": "toonface-head", "condition": "distance", "emotion": "anger",
                "example": 1, "audio": "audio/anger.wav",
                "channel_map": {}}]}

- ``take``: any file ``curves.formats.read_take`` reads (canonical JSON,
  Live Link CSV, Maya .anim) or a ``.blend`` whose action is the take.
- ``rig``: ``"toonface-head"`` (the procedural head) or a ``.blend``/``.glb``/
  ``.gltf`` whose shape keys carry ARKit names (spellings are mapped).
- ``audio``: a WAV muxed as AAC, or ``null`` for a silent clip.
- ``channel_map``: take channel -> rig control, for rigs whose shapes are not
  ARKit-named (e.g. ``{"browDownLeft": "Angry"}``).
- ``render.fps``: clip frame rate; ``null`` renders at each take's own rate.
  Width and height must be even (H.264 yuv420p).

Paths are relative to the manifest's folder (absolute paths are allowed).
The committed JSON Schema is ``stimuli.schema.json`` (regenerate with
``python -m data_schema.stimuli``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from data_schema._load import load_json_model
from data_schema.clips import CLIP_ID_PATTERN, unique_clip_ids

SCHEMA_ID = "toonface.stimuli/1"
SCHEMA_FILE = Path(__file__).with_name("stimuli.schema.json")


class RenderOptions(BaseModel):
    """Engine and picture size shared by every clip of a manifest."""

    model_config = ConfigDict(extra="forbid")

    engine: Literal["workbench", "cycles", "eevee"] = Field(
        default="workbench", description="Blender engine (workbench: fast, CPU; eevee needs a GPU)"
    )
    width: int = Field(default=640, ge=16, multiple_of=2, description="clip width in pixels (even)")
    height: int = Field(default=480, ge=16, multiple_of=2, description="clip height in pixels (even)")
    samples: int = Field(default=16, ge=1, le=4096, description="anti-aliasing / path-tracing samples")
    fps: float | None = Field(default=None, gt=0, description="clip frame rate; null = the take's rate")


class StimulusClip(BaseModel):
    """One clip to render: a take on a rig, with its study labels."""

    model_config = ConfigDict(extra="forbid")

    clip_id: str = Field(pattern=CLIP_ID_PATTERN, description="unique id; the MP4 is <clip_id>.mp4")
    take: str = Field(min_length=1, description="take file, relative to the manifest")
    rig: str = Field(default="toonface-head", description="'toonface-head' or a .blend/.glb/.gltf rig")
    condition: str = Field(min_length=1, description="artist, mocap, distance, sax, hmm, ...")
    emotion: str = Field(min_length=1, description="anger, happiness, ...")
    example: int = Field(default=1, ge=1, description="example number within condition and emotion")
    audio: str | None = Field(default=None, description="WAV file muxed as AAC, or null")
    channel_map: dict[str, str] = Field(default_factory=dict, description="take channel -> rig control")


class StimulusManifest(BaseModel):
    """Every clip of a study, rendered with the same camera, light and background."""

    model_config = ConfigDict(extra="forbid")

    schema_: Literal["toonface.stimuli/1"] = Field(default=SCHEMA_ID, alias="schema")
    render: RenderOptions = Field(default_factory=RenderOptions)
    clips: list[StimulusClip] = Field(min_length=1)

    @field_validator("clips")
    @classmethod
    def _unique_ids(cls, clips: list[StimulusClip]) -> list[StimulusClip]:
        return unique_clip_ids(clips)


def resolve(base: Path, p: str) -> Path:
    """A manifest path made absolute against the manifest's folder."""
    q = Path(p)
    return q if q.is_absolute() else base / q


def load_stimuli(path: str | Path) -> tuple[StimulusManifest, Path]:
    """Read and validate a stimulus manifest; return it and the folder its paths are relative to.

    Files named by clips are not checked here: a missing take, rig or WAV
    fails that clip only, when it is rendered.
    """
    path = Path(path)
    manifest = load_json_model(path, StimulusManifest, "stimulus manifest")
    return manifest, path.parent.resolve()


def json_schema() -> dict:
    """The JSON Schema of the stimulus manifest (what ``stimuli.schema.json`` holds)."""
    schema = StimulusManifest.model_json_schema(by_alias=True)
    schema["$id"] = SCHEMA_ID
    return schema


def schema_text() -> str:
    return json.dumps(json_schema(), indent=2, sort_keys=True) + "\n"


if __name__ == "__main__":  # regenerate the committed schema file
    SCHEMA_FILE.write_text(schema_text(), encoding="utf-8")
    sys.exit(0)
