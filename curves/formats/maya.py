"""Maya ``.anim`` ASCII (animImportExport 1.1): reading the file, its blocks and units.

Writing is :mod:`curves.formats.maya_write`.

A file has a header (``animVersion``, ``mayaVersion``, ``timeUnit``,
``linearUnit``, ``angularUnit``, ``startTime``, ``endTime``) and one block
per animated attribute::

    anim jawOpen jawOpen face 0 0 3;
    animData {
      input time;
      output unitless;
      weighted 1;
      preInfinity constant;
      postInfinity constant;
      keys {
        0 0 fixed fixed 1 1 0 0 0.125 0 0.125;
        12 0.8 spline linear 0 1 1;
      }
    }

A key line is ``time value inType outType tanLock weightLock breakdown``
followed by ``inAngle inWeight`` when ``inType`` is ``fixed`` and
``outAngle outWeight`` when ``outType`` is ``fixed``.  Times are in the
file's ``timeUnit`` (``film`` = 24 fps, ``ntsc`` = 30, ``ntscf`` = 60, ...),
values in its ``linearUnit``/``angularUnit`` for linear/angular outputs.

Key lines
    How key lines, tangent types and Maya's angle/weight pairs become
    toonface keys is :mod:`curves.formats.maya_keys`.

Per-curve units
    ``outputUnit`` in an ``animData`` block sets that curve's value unit
    (instead of the header's ``linearUnit``/``angularUnit``), and
    ``tangentAngleUnit`` the unit of its tangent angles, as Maya's
    animImportExport reads them; such a curve is converted into the header's
    unit, so every curve of the take shares ``take.meta["maya"]["units"]``.
    ``inputUnit`` must name the header's ``timeUnit`` (a curve timed in
    another unit is refused, naming the line).  Angular curves named like Live
    Link rotations (``headYaw``, ``rightEyeRoll``: :func:`is_radian_channel`)
    are read into radians, the unit the rest of toonface keeps them in.

Guarantees
    A take written by :mod:`curves.formats.maya_write` reads back with the
    same keys and tangents (``tests/test_formats_maya.py``,
    ``test_round_trip_keeps_keys_and_tangents``); static attributes are
    skipped and several nodes name channels ``node.leaf``
    (``test_static_attributes_and_multiple_nodes``); animVersion 1.0 keys
    read without a breakdown flag (``test_version_1_0_keys_have_no_breakdown_flag``);
    per-curve units and Live Link rotations in degrees read back as written
    (``test_live_link_rotations_are_degrees_in_the_file``,
    ``test_per_curve_output_unit``);
    a truncated, foreign or damaged file raises
    only :class:`~common.errors.ToonfaceError`, naming the line and channel
    (``test_truncated_and_foreign_files``, ``test_fuzzed_file_raises_only_toonface_error``).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

from common.errors import ToonfaceError
from curves.arkit import LIVELINK_ROTATIONS
from curves.formats._files import read_input_text
from curves.formats.maya_keys import parse_flag, parse_float, parse_keys
from curves.model import Curve, Take

__all__ = ["TIME_UNITS", "is_radian_channel", "read_anim"]

TIME_UNITS: dict[str, float] = {
    "game": 15.0,
    "film": 24.0,
    "pal": 25.0,
    "ntsc": 30.0,
    "show": 48.0,
    "palf": 50.0,
    "ntscf": 60.0,
}
_SECONDS_UNITS = {"sec": 1.0, "millisec": 1e-3, "min": 60.0, "hour": 3600.0}
LINEAR_UNITS_CM: dict[str, float] = {
    "mm": 0.1,
    "cm": 1.0,
    "m": 100.0,
    "km": 1e5,
    "in": 2.54,
    "ft": 30.48,
    "yd": 91.44,
    "mi": 160934.4,
}
ANGULAR_UNITS_RAD: dict[str, float] = {"deg": math.pi / 180.0, "rad": 1.0, "min": math.pi / 10800.0}
_FPS_UNIT = re.compile(r"^(\d+(?:\.\d+)?)fps$")
# Maya ignores comments; toonface keeps a channel's own name there when it is
# not a valid Maya attribute name (Lottie's "eyes/transform/position.y").
CHANNEL_COMMENT = "//toonface-channel "


def is_radian_channel(name: str) -> bool:
    """Whether channel ``name`` (or its leaf after the last ``.``) is a Live Link rotation (radians)."""
    return name.rsplit(".", 1)[-1] in LIVELINK_ROTATIONS


def _scaled(curve: Curve, factor: float) -> Curve:
    """``curve`` with values and slopes multiplied by ``factor`` (a change of unit; weights stay)."""
    if factor == 1.0:
        return curve
    keys = [
        replace(k, value=k.value * factor, in_slope=k.in_slope * factor, out_slope=k.out_slope * factor)
        for k in curve.keys
    ]
    return Curve(curve.name, keys)


def _rate(unit: str, path: Path, line: int) -> tuple[float, float]:
    """(frames per second of the take, file time units per frame)."""
    if unit in TIME_UNITS:
        return TIME_UNITS[unit], 1.0
    m = _FPS_UNIT.match(unit)
    if m:
        return float(m.group(1)), 1.0
    if unit in _SECONDS_UNITS:
        # times in seconds-like units: the take counts frames at 24 fps (Maya's default)
        return 24.0, 24.0 * _SECONDS_UNITS[unit]
    raise ToonfaceError(f"line {line}: unknown timeUnit {unit!r}", path=path)


class _Lines:
    """Statements of an .anim file: (line number, tokens), comments removed."""

    def __init__(self, text: str, path: Path) -> None:
        self.items: list[tuple[int, list[str]]] = []
        self.path = path
        for no, raw in enumerate(text.splitlines(), start=1):
            if raw.startswith(CHANNEL_COMMENT):
                try:
                    name = json.loads(raw[len(CHANNEL_COMMENT) :])
                except ValueError:
                    name = None
                if isinstance(name, str) and name:
                    self.items.append((no, ["__channel__", name]))
                continue
            line = re.split(r"//|#", raw, maxsplit=1)[0].strip()
            if not line:
                continue
            # braces are statements of their own; ';' ends a statement
            for part in re.split(r"([{}])", line):
                part = part.strip()
                if not part:
                    continue
                if part in "{}":
                    self.items.append((no, [part]))
                    continue
                for stmt in part.split(";"):
                    if stmt.strip():
                        self.items.append((no, stmt.split()))
        self.pos = 0

    def next(self, what: str) -> tuple[int, list[str]]:
        if self.pos >= len(self.items):
            raise ToonfaceError(f"file ends inside {what} (truncated?)", path=self.path)
        item = self.items[self.pos]
        self.pos += 1
        return item

    def peek(self) -> tuple[int, list[str]] | None:
        return self.items[self.pos] if self.pos < len(self.items) else None


def read_anim(path: str | Path) -> Take:
    """Read a Maya ``.anim`` file.

    Returns
    -------
    Take
        One curve per animated attribute, named by the attribute's leaf name
        (``node.leaf`` when the file animates more than one node); times in
        frames at the file's ``timeUnit``.  ``take.meta["maya"]`` keeps the
        units, each channel's node, attribute and output type, and any
        approximations, so :func:`~curves.formats.maya_write.write_anim` writes the
        same file back.

    Raises
    ------
    ToonfaceError
        On a malformed or truncated file, naming the line and channel.
    """
    path = Path(path)
    text = read_input_text(path)
    lines = _Lines(text, path)
    header: dict[str, str] = {}
    blocks: list[dict[str, Any]] = []
    approximated: list[str] = []
    fps, per_frame = 24.0, 1.0
    own_name: str | None = None
    while lines.peek() is not None:
        line, tok = lines.next("the file")
        key = tok[0]
        if key == "__channel__":
            own_name = tok[1]
            continue
        if key == "anim":
            if len(tok) not in (2, 4, 5, 7):
                raise ToonfaceError(f"line {line}: malformed anim line {' '.join(tok)!r}", path=path)
            if len(tok) >= 4:
                full, leaf, node = tok[1], tok[2], tok[3]
            else:
                full = leaf = tok[1]
                node = ""
            nxt = lines.peek()
            if nxt is None or nxt[1][0] != "animData":
                continue  # a static attribute: no curve
            block = {"line": line, "full": full, "leaf": leaf, "node": node, "own": own_name}
            own_name = None
            blocks.append({**block, **_anim_data(lines, path)})
        elif key in ("animVersion", "mayaVersion", "timeUnit", "linearUnit", "angularUnit"):
            if len(tok) != 2:
                raise ToonfaceError(f"line {line}: {key} needs one value", path=path)
            header[key] = tok[1]
            if key == "timeUnit":
                fps, per_frame = _rate(tok[1], path, line)
        elif key in ("startTime", "endTime", "startUnitless", "endUnitless"):
            if len(tok) != 2:
                raise ToonfaceError(f"line {line}: {key} needs one value", path=path)
            parse_float(tok[1], path, line, key)
        else:
            raise ToonfaceError(f"line {line}: unexpected {key!r}", path=path)
    if "animVersion" not in header:
        raise ToonfaceError("not a Maya .anim file: no animVersion line", path=path)
    lin = header.get("linearUnit", "cm")
    ang = header.get("angularUnit", "deg")
    if lin not in LINEAR_UNITS_CM:
        raise ToonfaceError(f"unknown linearUnit {lin!r}", path=path)
    if ang not in ANGULAR_UNITS_RAD:
        raise ToonfaceError(f"unknown angularUnit {ang!r}", path=path)
    nodes = {b["node"] for b in blocks}
    curves: dict[str, Curve] = {}
    channels: dict[str, dict[str, str]] = {}
    for b in blocks:
        name = b["own"] or (b["leaf"] if len(nodes) <= 1 else f"{b['node']}.{b['leaf']}")
        if name in curves:
            raise ToonfaceError(f"line {b['line']}: channel {name!r} appears twice", path=path)
        if b["input"] != "time":
            approximated.append(f"{name}: input {b['input']} (driven key) skipped")
            continue
        out = b["output"]
        curves[name] = _block_curve(b, name, header, fps, per_frame, path, approximated)
        channels[name] = {"node": b["node"], "attr": b["full"], "leaf": b["leaf"], "output": out}
        for inf in ("preInfinity", "postInfinity"):
            if b[inf] != "constant":
                approximated.append(f"{name}: {inf} {b[inf]} read as constant")
    meta = {
        "source": str(path),
        "format": "maya-anim",
        "maya": {
            "units": {"linear": lin, "angular": ang, "time": header.get("timeUnit", "film")},
            "channels": channels,
            "approximated": approximated,
        },
    }
    return Take(curves, fps=fps, rig=next(iter(nodes)) if len(nodes) == 1 else "maya", meta=meta)


def _block_curve(
    b: dict[str, Any], name: str, header: dict[str, str], fps: float, per_frame: float, path: Path,
    approximated: list[str],
) -> Curve:  # fmt: skip
    """One animData block as a curve in the header's units (radians for a Live Link rotation)."""
    out = b["output"]
    lin, ang = header.get("linearUnit", "cm"), header.get("angularUnit", "deg")
    unit, table = {"linear": (lin, LINEAR_UNITS_CM), "angular": (ang, ANGULAR_UNITS_RAD)}.get(out, (None, {}))
    own, own_line = b.get("outputUnit", (unit, b["line"]))
    if unit is not None and own not in table:
        raise ToonfaceError(
            f"line {own_line}: channel {name!r}: outputUnit {own!r} is not one of {', '.join(table)}",
            path=path,
        )
    if "inputUnit" in b:
        given, line = b["inputUnit"]
        if _rate(given, path, line) != (fps, per_frame):
            raise ToonfaceError(
                f"line {line}: channel {name!r}: inputUnit {given} differs from the file's timeUnit "
                f"{header.get('timeUnit', 'film')} (a curve timed in a unit of its own is not read)",
                path=path,
            )
    curve = parse_keys(
        b["keys"], name, b["weighted"], fps, per_frame, table[own] if unit is not None else 1.0,
        ANGULAR_UNITS_RAD[b.get("tangentAngleUnit", ang)], path, approximated,
        has_breakdown=header.get("animVersion") != "1.0",
    )  # fmt: skip
    if out == "angular" and is_radian_channel(name):
        return _scaled(curve, ANGULAR_UNITS_RAD[own])  # a Live Link rotation: radians
    return _scaled(curve, table[own] / table[unit]) if unit is not None else curve


def _anim_data(lines: _Lines, path: Path) -> dict[str, Any]:
    line, tok = lines.next("animData")
    if lines.next("animData")[1] != ["{"]:
        raise ToonfaceError(f"line {line}: animData must be followed by '{{'", path=path)
    data: dict[str, Any] = {
        "input": "time",
        "output": "unitless",
        "weighted": False,
        "preInfinity": "constant",
        "postInfinity": "constant",
        "keys": [],
    }
    while True:
        line, tok = lines.next("animData")
        if tok == ["}"]:
            return data
        key = tok[0]
        if key == "keys":
            if lines.next("keys")[1] != ["{"]:
                raise ToonfaceError(f"line {line}: keys must be followed by '{{'", path=path)
            while True:
                kline, ktok = lines.next("keys")
                if ktok == ["}"]:
                    break
                data["keys"].append((kline, ktok))
        elif key in ("inputUnit", "outputUnit"):  # this curve's own units (checked by read_anim)
            if len(tok) != 2:
                raise ToonfaceError(f"line {line}: {key} needs one value", path=path)
            data[key] = (tok[1], line)
        elif key in ("input", "output", "preInfinity", "postInfinity", "weighted"):
            if len(tok) != 2:
                raise ToonfaceError(f"line {line}: {key} needs one value", path=path)
            if key == "weighted":
                data[key] = parse_flag(tok[1], path, line, "weighted")
            else:
                data[key] = tok[1]
        elif key == "tangentAngleUnit":  # the unit of this curve's tangent angles
            if len(tok) != 2 or tok[1] not in ANGULAR_UNITS_RAD:
                raise ToonfaceError(f"line {line}: tangentAngleUnit must be one of deg, rad, min", path=path)
            data["tangentAngleUnit"] = tok[1]
        else:
            raise ToonfaceError(f"line {line}: unexpected {key!r} in animData", path=path)
