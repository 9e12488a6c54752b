"""Canonical take JSON (read and write), the lossless interchange.

The layout and the field meanings are in :mod:`data_schema.take`; the file is
validated against :class:`data_schema.take.TakeModel` on reading.  Every
field of every :class:`~curves.model.Key` is written, floats with Python's
shortest round-trip repr, so ``read_canonical(write_canonical(take))``
returns bit-identical keys (``tests/test_formats_canonical.py``,
``test_round_trip_is_bit_exact``); a bad document raises naming the channel
and key, and a failed write leaves no file (the other tests there).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from common.atomic import atomic_write
from common.errors import ToonfaceError
from curves.formats._files import read_input_text
from curves.model import Curve, Key, Take
from data_schema.take import FORMAT_NAME, FORMAT_VERSION, KeyModel, TakeModel

__all__ = ["is_canonical", "read_canonical", "take_from_json", "take_to_json", "write_canonical"]


def is_canonical(obj: Any) -> bool:
    """Whether a parsed JSON document claims to be a canonical take."""
    return isinstance(obj, dict) and obj.get("format") == FORMAT_NAME


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def load_json(path: str | Path) -> Any:
    """Parse a JSON file strictly (no NaN/Infinity); errors become ToonfaceError."""
    path = Path(path)
    text = read_input_text(path)
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise ToonfaceError(
            f"not valid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}", path=path
        ) from None
    except ValueError as exc:  # NaN/Infinity, or numbers too long for int()
        raise ToonfaceError(f"not valid JSON: {exc}", path=path) from None
    except RecursionError:
        raise ToonfaceError("JSON nested too deeply", path=path) from None


def _where(obj: Any, loc: tuple[Any, ...]) -> str:
    """Human wording of a pydantic error location, naming channel and key."""
    parts: list[str] = []
    if len(loc) >= 2 and loc[0] == "curves" and isinstance(loc[1], int):
        name = None
        try:
            name = obj["curves"][loc[1]]["name"]
        except (KeyError, IndexError, TypeError):
            pass
        parts.append(f"channel {name!r}" if isinstance(name, str) else f"curve {loc[1]}")
        rest = loc[2:]
        if len(rest) >= 2 and rest[0] == "keys" and isinstance(rest[1], int):
            parts.append(f"key {rest[1]}")
            rest = rest[2:]
        if rest and rest != ("keys",):
            parts.append(".".join(str(p) for p in rest))
    elif loc:
        parts.append(".".join(str(p) for p in loc))
    return ", ".join(parts) if parts else "top level"


def take_from_json(obj: Any, path: str | Path = "<json>") -> Take:
    """Build a :class:`Take` from a parsed canonical JSON document."""
    try:
        model = TakeModel.model_validate(obj)
    except ValidationError as exc:
        err = exc.errors()[0]
        more = f" (and {exc.error_count() - 1} more problems)" if exc.error_count() > 1 else ""
        msg = str(err["msg"]).removeprefix("Value error, ")
        raise ToonfaceError(f"{_where(obj, tuple(err['loc']))}: {msg}{more}", path=path) from None
    except RecursionError:
        raise ToonfaceError("JSON nested too deeply", path=path) from None
    curves: dict[str, Curve] = {}
    try:
        for cm in model.curves:
            keys = [Key(**k.model_dump()) for k in cm.keys]
            curves[cm.name] = Curve(cm.name, keys)
        return Take(curves, fps=model.fps, rig=model.rig, meta=dict(model.meta))
    except ToonfaceError as exc:
        raise ToonfaceError(str(exc), path=path) from None


def read_canonical(path: str | Path) -> Take:
    """Read a canonical take JSON file.

    Raises
    ------
    ToonfaceError
        Naming the file, the channel and key, and what is wrong.
    """
    obj = load_json(path)
    if not is_canonical(obj):
        raise ToonfaceError(f'not a toonface take (no "format": "{FORMAT_NAME}")', path=path)
    return take_from_json(obj, path)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, (set, tuple)):
        return list(o)
    raise TypeError(f"meta value of type {type(o).__name__} cannot be written to JSON")


_DEFAULTS = {
    f: KeyModel.model_fields[f].default for f in ("in_weight", "out_weight", "tangent_type", "breakdown")
}


def _key_dict(k: Key) -> dict[str, Any]:
    """A key's JSON object; weights, tangent type and breakdown flag are left
    out when they equal the schema default (reading fills them back in exactly)."""
    d: dict[str, Any] = {
        "time": float(k.time),
        "value": float(k.value),
        "interpolation": k.interpolation,
        "in_slope": float(k.in_slope),
        "out_slope": float(k.out_slope),
        "in_weight": float(k.in_weight),
        "out_weight": float(k.out_weight),
        "tangent_type": str(k.tangent_type),
        "breakdown": bool(k.breakdown),
    }
    for f, default in _DEFAULTS.items():
        if d[f] == default and type(d[f]) is type(default):
            del d[f]
    return d


def take_to_json(take: Take) -> dict[str, Any]:
    """The canonical JSON document of ``take`` (a plain dict)."""
    if not math.isfinite(take.fps):
        raise ToonfaceError(f"take fps {take.fps!r} is not finite")
    for c in take.curves.values():
        c.validate()
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "fps": float(take.fps),
        "rig": take.rig,
        "meta": take.meta,
        "curves": [{"name": c.name, "keys": [_key_dict(k) for k in c.keys]} for c in take.curves.values()],
    }


def _dumps(doc: dict[str, Any]) -> str:
    """Readable and diff-friendly: header fields indented, one key per line."""
    head = {k: v for k, v in doc.items() if k != "curves"}
    dump = lambda o: json.dumps(o, allow_nan=False, default=_json_default)  # noqa: E731
    curves = ",\n".join(
        f'  {{"name": {dump(c["name"])}, "keys": [\n' + ",\n".join(f"   {dump(k)}" for k in c["keys"]) + "]}"
        for c in doc["curves"]
    )
    top = json.dumps(head, indent=1, allow_nan=False, default=_json_default)
    return top[:-2] + ',\n "curves": [\n' + curves + "\n ]\n}\n"


def write_canonical(take: Take, path: str | Path) -> Path:
    """Write ``take`` as canonical JSON, atomically (one key per line)."""
    path = Path(path)
    doc = take_to_json(take)
    try:
        text = _dumps(doc)
    except (TypeError, ValueError) as exc:
        raise ToonfaceError(f"cannot write take: {exc}", path=path) from None
    with atomic_write(path) as fh:
        fh.write(text)
    return path
