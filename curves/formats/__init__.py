"""Curve file formats, chosen by file extension.

==================  ========  =====  ==========================================
extension           read      write  module
==================  ========  =====  ==========================================
``.json``           yes       yes    :mod:`.canonical` (or :mod:`.lottie`, by content)
``.csv``            yes       no     :mod:`.livelink` (Live Link Face / ARKit)
``.anim``           yes       yes    :mod:`.maya`, :mod:`.maya_write` (Maya animImportExport 1.1)
``.gltf``/``.glb``  yes       yes    :mod:`.gltf`, :mod:`.gltf_write` (glTF 2.0 animation)
``.vrma``           yes       yes    :mod:`.gltf`, :mod:`.vrma_write` (VRM animation 1.0)
``.fbx``            yes       no     :mod:`.fbx` (FBX ASCII animation curves)
``.flr``            yes       no     :mod:`.flare` (Flare / 2Dimensions binary)
==================  ========  =====  ==========================================

:func:`read_take` and :func:`write_take` are the two calls other stages use;
each format module also has its own ``read_*``/``write_*``.  An extension no
reader or writer takes is a :class:`~common.errors.ToonfaceError` naming the
ones that are (``tests/test_formats_canonical.py``,
``test_nan_truncated_and_foreign_json``); every writable format converts
back (``tests/test_curves_cli.py``, ``test_convert_round_trips``,
``test_convert_round_trips_a_vrma``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from common.errors import ToonfaceError
from curves.model import Take

__all__ = ["READ_EXTENSIONS", "WRITE_EXTENSIONS", "read_take", "write_take"]

# extension -> (module, function); modules load on first use.
_READERS: dict[str, tuple[str, str]] = {
    ".csv": ("curves.formats.livelink", "read_livelink"),
    ".anim": ("curves.formats.maya", "read_anim"),
    ".gltf": ("curves.formats.gltf", "read_gltf"),
    ".glb": ("curves.formats.gltf", "read_gltf"),
    ".vrma": ("curves.formats.gltf", "read_gltf"),
    ".fbx": ("curves.formats.fbx", "read_fbx"),
    ".flr": ("curves.formats.flare", "read_flare"),
    "_lottie": ("curves.formats.lottie", "read_lottie"),
}
_WRITERS: dict[str, tuple[str, str]] = {
    ".json": ("curves.formats.canonical", "write_canonical"),
    ".anim": ("curves.formats.maya_write", "write_anim"),
    ".gltf": ("curves.formats.gltf_write", "write_gltf"),
    ".glb": ("curves.formats.gltf_write", "write_gltf"),
    ".vrma": ("curves.formats.vrma_write", "write_vrma"),
}
READ_EXTENSIONS: tuple[str, ...] = (".json", *(e for e in _READERS if not e.startswith("_")))
WRITE_EXTENSIONS: tuple[str, ...] = tuple(_WRITERS)


def _function(spec: tuple[str, str]) -> Callable[..., Any]:
    module, name = spec
    return getattr(importlib.import_module(module), name)


def _read_json(path: Path, **kw: Any) -> Take:
    from curves.formats import canonical

    obj = canonical.load_json(path)
    if canonical.is_canonical(obj):
        return canonical.take_from_json(obj, path)
    if isinstance(obj, dict) and "layers" in obj and "fr" in obj:
        return _function(_READERS["_lottie"])(path, data=obj, **kw)
    raise ToonfaceError(
        'JSON is neither a toonface take ("format": "toonface-take") nor a Lottie animation', path=path
    )


def read_take(path: str | Path, **kw: Any) -> Take:
    """Read any supported curve file into a :class:`Take` (format by extension).

    Extra keyword arguments go to the format's reader (e.g. ``fps=`` for
    Live Link CSV).  An unknown extension raises :class:`ToonfaceError`.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".json":
        return _read_json(path, **kw)
    if ext not in _READERS or ext.startswith("_"):
        raise ToonfaceError(
            f"unknown extension {ext or '(none)'!r}; can read {', '.join(READ_EXTENSIONS)}", path=path
        )
    return _function(_READERS[ext])(path, **kw)


def write_take(take: Take, path: str | Path, **kw: Any) -> Path:
    """Write ``take`` in the format its extension names, atomically."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in _WRITERS:
        raise ToonfaceError(
            f"cannot write extension {ext or '(none)'!r}; can write {', '.join(WRITE_EXTENSIONS)}",
            path=path,
        )
    return _function(_WRITERS[ext])(take, path, **kw)
