"""The clip manifest: what `toonface render clips` writes and the study reads.

``clips/manifest.json``::

    {"schema": "toonface.clips/1",
     "clips": [{"clip_id": "anger-distance-1", "condition": "distance",
                "emotion": "anger", "example": 1, "path": "anger-distance-1.mp4",
                "frames": 120, "fps": 30.0, "duration": 4.0, "sha256": "...",
                "width": 640, "height": 480, "audio": true}]}

``path`` is relative to the manifest's folder (absolute paths are allowed).
"""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel, ConfigDict, Field, field_validator

from common.errors import ToonfaceError
from data_schema._load import load_json_model

T = TypeVar("T")

CLIP_ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"


def unique_clip_ids(clips: list[T]) -> list[T]:
    """``clips`` unchanged if no two share a ``clip_id`` (a manifest validator)."""
    seen: set[str] = set()
    for c in clips:
        if c.clip_id in seen:
            raise ValueError(f"clip id {c.clip_id!r} appears twice")
        seen.add(c.clip_id)
    return clips


class ClipEntry(BaseModel):
    model_config = ConfigDict(extra="forbid")

    clip_id: str = Field(pattern=CLIP_ID_PATTERN)
    condition: str
    emotion: str
    example: int = Field(ge=1)
    path: str
    frames: int = Field(ge=1)
    fps: float = Field(gt=0)
    duration: float = Field(gt=0)
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    width: int = Field(default=640, ge=1)
    height: int = Field(default=480, ge=1)
    audio: bool = False


class ClipManifest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    schema_: str = Field(default="toonface.clips/1", alias="schema")
    clips: list[ClipEntry]

    @field_validator("clips")
    @classmethod
    def _unique_ids(cls, clips: list[ClipEntry]) -> list[ClipEntry]:
        return unique_clip_ids(clips)


def load_clip_manifest(path: str | Path, check_files: bool = True) -> tuple[ClipManifest, Path]:
    """Read and validate a clip manifest; return it and the folder paths are relative to.

    With ``check_files`` every clip's file must exist (checked before any trial).
    """
    path = Path(path)
    manifest = load_json_model(path, ClipManifest, "clip manifest")
    base = path.parent
    if check_files:
        for c in manifest.clips:
            p = Path(c.path) if Path(c.path).is_absolute() else base / c.path
            if not p.is_file():
                raise ToonfaceError(f"clip {c.clip_id!r}: file {p} does not exist", path=path)
    return manifest, base
