"""Maya ``.anim`` ASCII (animImportExport 1.1): reading, and the conventions.

Writing is :mod:`stylize.formats.maya_write`.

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

Angle and weight
    Maya keeps a tangent as a vector ``(x, y)`` with ``x`` in **seconds** and
    ``y`` in the attribute's *internal* unit (centimetres, radians), whatever
    units the file and the user interface show; the Bezier control point is
    the key plus ``(x, y) / 3`` (as Autodesk's animX evaluates it).  The file
    stores that vector in polar form: ``angle = atan2(y, x)`` (written in the
    file's angular unit) and ``weight = hypot(x, y)``.  Hence, with ``s`` the
    internal units per file value unit and ``fps`` the file's frame rate:

    * slope in file value units per frame: ``tan(angle) / (s * fps)``
      (the angle in the curve's ``tangentAngleUnit``, else the file's
      ``angularUnit``);
    * handle length in seconds: ``weight * cos(angle) / 3``, which as a
      fraction of the neighbouring interval is toonface's tangent weight.

    On a non-weighted curve (``weighted 0``) Maya ignores the weight and the
    handle is a third of the interval (toonface weight 1/3).

Tangent types Maya computes itself (``spline``, ``clamped``, ``plateau``,
``auto``, ``fast``, ``slow``) are read as the Catmull-Rom slope
``(v[i+1]-v[i-1]) / (t[i+1]-t[i-1])`` (one-sided at the ends), made flat at
a local extremum for ``clamped``/``plateau``/``auto`` and at the ends for
``plateau``; ``flat`` is 0 and ``linear`` the slope towards the neighbour.
Maya refines some of these (auto's overshoot guard); files that must
reproduce Maya's curve exactly should use ``fixed`` tangents, which is what
the writer emits for every Bezier tangent.  An out tangent ``step`` holds
the key's value (``constant``); ``stepnext`` (hold the next value) has no
toonface equivalent and is read as ``constant`` and listed in
``take.meta["maya"]["approximated"]``.  A segment is ``linear`` when the out
tangent and the next key's in tangent are both ``linear``, as in Maya.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stylize.errors import ToonfaceError
from stylize.formats._files import read_input_text
from stylize.model import NONWEIGHTED, Curve, Key, Take

__all__ = ["TIME_UNITS", "read_anim"]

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
COMPUTED_TYPES = ("spline", "clamped", "plateau", "auto", "fast", "slow")
TANGENT_NAMES = ("fixed", "linear", "flat", "step", "stepnext", *COMPUTED_TYPES)
_FPS_UNIT = re.compile(r"^(\d+(?:\.\d+)?)fps$")
# Maya ignores comments; toonface keeps a channel's own name there when it is
# not a valid Maya attribute name (Lottie's "eyes/transform/position.y").
CHANNEL_COMMENT = "//toonface-channel "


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


def _float(tok: str, path: Path, line: int, what: str) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise ToonfaceError(f"line {line}: {what} {tok!r} is not a number", path=path) from None
    if not math.isfinite(v):
        raise ToonfaceError(f"line {line}: {what} {tok!r} is not finite", path=path)
    return v


def _flag(tok: str, path: Path, line: int, what: str) -> bool:
    if tok not in ("0", "1"):
        raise ToonfaceError(f"line {line}: {what} must be 0 or 1, got {tok!r}", path=path)
    return tok == "1"


def _computed_slope(kind: str, t: list[float], v: list[float], i: int) -> float:
    n = len(t)
    if n < 2 or kind == "flat":
        return 0.0
    if i == 0:
        s = (v[1] - v[0]) / (t[1] - t[0])
        return 0.0 if kind == "plateau" else s
    if i == n - 1:
        s = (v[-1] - v[-2]) / (t[-1] - t[-2])
        return 0.0 if kind == "plateau" else s
    if kind in ("clamped", "plateau", "auto"):
        lo, hi = sorted((v[i - 1], v[i + 1]))
        if not lo < v[i] < hi:
            return 0.0
    return (v[i + 1] - v[i - 1]) / (t[i + 1] - t[i - 1])


@dataclass(frozen=True)
class _Side:
    """What reading one key's tangent needs to know about its curve."""

    name: str
    i: int
    line: int
    times: list[float]
    vals: list[float]
    weighted: bool
    fps: float
    scale: float
    path: Path

    def tangent(
        self, kind: str, fixed: tuple[float, float] | None, d: float, incoming: bool
    ) -> tuple[float, float]:
        """(slope per frame, toonface weight) of one side of key ``i``."""
        i, n = self.i, len(self.times)
        where = f"line {self.line}: channel {self.name!r} key {i}:"
        if kind == "fixed" and fixed is not None:
            ang, w = fixed
            if abs(math.cos(ang)) < 1e-12:
                raise ToonfaceError(
                    f"{where} a vertical tangent, which a function curve cannot hold", path=self.path
                )
            slope = math.tan(ang) / (self.scale * self.fps)
            if not self.weighted:
                return slope, NONWEIGHTED
            if w < 0:
                raise ToonfaceError(f"{where} negative tangent weight {w:g}", path=self.path)
            return slope, (w * math.cos(ang) / 3.0) * self.fps / d
        if kind == "linear":
            j = i - 1 if incoming else i + 1
            if 0 <= j < n:
                return (self.vals[i] - self.vals[j]) / (self.times[i] - self.times[j]), NONWEIGHTED
            return 0.0, NONWEIGHTED
        if kind in ("step", "stepnext"):
            return 0.0, NONWEIGHTED
        return _computed_slope(kind, self.times, self.vals, i), NONWEIGHTED


def _parse_keys(
    rows: list[tuple[int, list[str]]],
    name: str,
    weighted: bool,
    fps: float,
    per_frame: float,
    scale: float,
    angle_rad: float,
    path: Path,
    approximated: list[str],
    has_breakdown: bool = True,
) -> Curve:
    """Turn key lines into Keys (see the module docstring for the mapping)."""
    raw = []
    for i, (line, tok) in enumerate(rows):
        where = f"channel {name!r} key {i}:"
        if not has_breakdown and len(tok) >= 6:  # animVersion 1.0 keys have no breakdown flag
            tok = [*tok[:6], "0", *tok[6:]]
        if len(tok) < 7:
            raise ToonfaceError(f"line {line}: {where} a key needs at least 7 fields", path=path)
        t = _float(tok[0], path, line, f"{where} time") * per_frame
        val = _float(tok[1], path, line, f"{where} value")
        itype, otype = tok[2], tok[3]
        for ty in (itype, otype):
            if ty not in TANGENT_NAMES:
                raise ToonfaceError(f"line {line}: {where} unknown tangent type {ty!r}", path=path)
        _flag(tok[4], path, line, f"{where} tanLock")
        _flag(tok[5], path, line, f"{where} weightLock")
        breakdown = _flag(tok[6], path, line, f"{where} breakdown")
        rest = tok[7:]
        need = 2 * (itype == "fixed") + 2 * (otype == "fixed")
        if len(rest) != need:
            raise ToonfaceError(
                f"line {line}: {where} {len(rest)} angle/weight fields, expected {need} "
                f"for tangent types {itype}/{otype}",
                path=path,
            )
        fixed_in = fixed_out = None
        if itype == "fixed":
            fixed_in = (
                _float(rest[0], path, line, f"{where} in angle") * angle_rad,
                _float(rest[1], path, line, f"{where} in weight"),
            )
            rest = rest[2:]
        if otype == "fixed":
            fixed_out = (
                _float(rest[0], path, line, f"{where} out angle") * angle_rad,
                _float(rest[1], path, line, f"{where} out weight"),
            )
        raw.append((line, t, val, itype, otype, breakdown, fixed_in, fixed_out))

    times = [r[1] for r in raw]
    vals = [r[2] for r in raw]
    for j in range(1, len(times)):
        if not times[j] > times[j - 1]:
            raise ToonfaceError(
                f"line {raw[j][0]}: channel {name!r}: key {j} at time {times[j]:g} does not come "
                f"after key {j - 1} at time {times[j - 1]:g} (key times must increase)",
                path=path,
            )
    n = len(raw)
    keys = []
    for i, (line, t, val, itype, otype, breakdown, fin, fout) in enumerate(raw):
        d_prev = times[i] - times[i - 1] if i > 0 else (times[1] - times[0] if n > 1 else 1.0)
        d_next = times[i + 1] - times[i] if i < n - 1 else (times[-1] - times[-2] if n > 1 else 1.0)

        ctx = _Side(name, i, line, times, vals, weighted, fps, scale, path)
        in_slope, in_w = ctx.tangent(itype, fin, d_prev, incoming=True)
        out_slope, out_w = ctx.tangent(otype, fout, d_next, incoming=False)
        if otype in ("step", "stepnext"):
            interp = "constant"
            if otype == "stepnext":
                approximated.append(f"{name} key {i}: stepnext read as step")
        elif otype == "linear" and i < n - 1 and raw[i + 1][3] == "linear":
            interp = "linear"
        else:
            interp = "bezier"
        ttype = otype if itype == otype else f"{itype}/{otype}"
        keys.append(Key(t, val, interp, in_slope, out_slope, in_w, out_w, ttype, breakdown))
    return Curve(name, keys)


def read_anim(path: str | Path) -> Take:
    """Read a Maya ``.anim`` file.

    Returns
    -------
    Take
        One curve per animated attribute, named by the attribute's leaf name
        (``node.leaf`` when the file animates more than one node); times in
        frames at the file's ``timeUnit``.  ``take.meta["maya"]`` keeps the
        units, each channel's node, attribute and output type, and any
        approximations, so :func:`~stylize.formats.maya_write.write_anim` writes the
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
            _float(tok[1], path, line, key)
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
        scale = {"linear": LINEAR_UNITS_CM[lin], "angular": ANGULAR_UNITS_RAD[ang]}.get(out, 1.0)
        curves[name] = _parse_keys(
            b["keys"], name, b["weighted"], fps, per_frame, scale,
            ANGULAR_UNITS_RAD[b.get("tangentAngleUnit", ang)], path, approximated,
            has_breakdown=header.get("animVersion") != "1.0",
        )  # fmt: skip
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
        elif key in ("input", "output", "preInfinity", "postInfinity", "weighted"):
            if len(tok) != 2:
                raise ToonfaceError(f"line {line}: {key} needs one value", path=path)
            if key == "weighted":
                data[key] = _flag(tok[1], path, line, "weighted")
            else:
                data[key] = tok[1]
        elif key == "tangentAngleUnit":  # the unit of this curve's tangent angles
            if len(tok) != 2 or tok[1] not in ANGULAR_UNITS_RAD:
                raise ToonfaceError(f"line {line}: tangentAngleUnit must be one of deg, rad, min", path=path)
            data["tangentAngleUnit"] = tok[1]
        else:
            raise ToonfaceError(f"line {line}: unexpected {key!r} in animData", path=path)
