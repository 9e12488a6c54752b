"""The library file: every example take of a built library in one JSON document.

``library.json``::

    {"format": "toonface-library", "version": 1, "mapping": "noto-arkit",
     "credit": "...", "license": "CC BY 4.0", "skipped": ["..."],
     "takes": [<canonical take>, ...]}

Each take is the canonical take JSON of :mod:`data_schema.take` (written by
:func:`curves.formats.canonical.take_to_json`, read back by
``take_from_json``), one take per line, floats in shortest round-trip
form, so a write/read cycle is bit-exact (``tests/test_library.py``,
``test_library_file_round_trips``).  The write is atomic.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from common.atomic import atomic_write
from common.errors import ToonfaceError
from curves.formats.canonical import load_json, take_from_json, take_to_json
from curves.model import Database, Take

__all__ = ["LIBRARY_FORMAT", "is_library", "read_library", "write_library"]

LIBRARY_FORMAT = "toonface-library"
VERSION = 1


def is_library(obj: Any) -> bool:
    """Whether a parsed JSON document claims to be a library file."""
    return isinstance(obj, dict) and obj.get("format") == LIBRARY_FORMAT


def write_library(takes: Sequence[Take], path: str | Path, header: dict[str, Any] | None = None) -> Path:
    """Write ``takes`` as a library file, atomically; ``header`` adds fields (mapping, credit, skipped)."""
    path = Path(path)
    head = {"format": LIBRARY_FORMAT, "version": VERSION, **(header or {})}
    try:
        docs = [json.dumps(take_to_json(t), allow_nan=False, separators=(",", ":")) for t in takes]
        top = json.dumps(head, indent=1, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ToonfaceError(f"cannot write library: {exc}", path=path) from None
    text = top[:-2] + ',\n "takes": [\n' + ",\n".join(docs) + "\n ]\n}\n"
    with atomic_write(path) as fh:
        fh.write(text)
    return path


def read_library(path: str | Path) -> Database:
    """Read a library file into a :class:`Database` (each take checked as a canonical take)."""
    path = Path(path)
    obj = load_json(path)
    if not is_library(obj):
        raise ToonfaceError(f'not a toonface library (no "format": "{LIBRARY_FORMAT}")', path=path)
    if obj.get("version") != VERSION:
        raise ToonfaceError(f"library version {obj.get('version')!r} is not {VERSION}", path=path)
    takes = obj.get("takes")
    if not isinstance(takes, list):
        raise ToonfaceError("library has no list of takes", path=path)
    out = []
    for i, t in enumerate(takes):
        try:
            out.append(take_from_json(t, path))
        except ToonfaceError as exc:
            msg = str(exc).removeprefix(f"{path}: ")
            raise ToonfaceError(f"take {i}: {msg}", path=path) from None
    return Database(out)
