"""Content hashes of a stage's inputs and outputs.

A stage is skipped when the hashes of everything it reads (files, folders,
its part of the config, the source of the code that runs it:
:mod:`protocol.codehash`) equal those recorded in its manifest, and its
recorded outputs are still intact.
Hashes are SHA-256 over bytes; a folder hashes its files' relative paths and
contents in sorted order, so renaming or editing any file changes it.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

_CHUNK = 1 << 20


def file_sha256(path: str | Path) -> str:
    """SHA-256 of one file's bytes, as hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def tree_files(root: str | Path, ignore: Iterable[str] = ()) -> list[Path]:
    """Every regular file under ``root`` (sorted, relative), skipping hidden temp files and ``ignore``."""
    root = Path(root)
    skip = set(ignore)
    out = []
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if not p.is_file() or rel.as_posix() in skip:
            continue
        if any(part.startswith(".") and part.endswith(".tmp") for part in rel.parts):
            continue
        if "__pycache__" in rel.parts:
            continue
        out.append(rel)
    return out


def path_sha256(path: str | Path, ignore: Iterable[str] = ()) -> str:
    """SHA-256 of a file, or of a folder's relative file names and contents."""
    path = Path(path)
    if path.is_file():
        return file_sha256(path)
    h = hashlib.sha256()
    for rel in tree_files(path, ignore):
        h.update(rel.as_posix().encode() + b"\0")
        h.update(file_sha256(path / rel).encode() + b"\n")
    return h.hexdigest()


def value_sha256(value: Any) -> str:
    """SHA-256 of a JSON-able value in canonical form (sorted keys, no spaces)."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def outputs_manifest(root: str | Path, ignore: Iterable[str] = ()) -> dict[str, str]:
    """``{relative path: sha256}`` of every file a stage wrote under ``root``."""
    root = Path(root)
    return {rel.as_posix(): file_sha256(root / rel) for rel in tree_files(root, ignore)}


def outputs_intact(root: str | Path, recorded: Mapping[str, str]) -> bool:
    """True when every recorded output still exists with the recorded content."""
    root = Path(root)
    for rel, digest in recorded.items():
        p = root / rel
        if not p.is_file() or file_sha256(p) != digest:
            return False
    return True
