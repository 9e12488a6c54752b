"""JSON Schema documents of the pydantic models, written beside their modules."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pydantic import BaseModel

BASE_ID = "https://toonface.invalid/schemas/"


def schema_document(model: type[BaseModel], filename: str, by_alias: bool = True) -> dict[str, Any]:
    """The draft 2020-12 JSON Schema of ``model``, with ``$id`` naming ``filename``."""
    schema = model.model_json_schema(by_alias=by_alias)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = BASE_ID + filename
    return schema


def write_schema_document(schema: dict[str, Any], path: str | Path) -> Path:
    """Write ``schema`` as sorted, indented JSON (the committed form)."""
    path = Path(path)
    path.write_text(json.dumps(schema, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return path
