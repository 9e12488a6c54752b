"""Maya ``.anim`` key lines to toonface Keys: tangent types, angle and weight.

:func:`parse_keys` turns one curve's key lines (``time value inType outType
tanLock weightLock breakdown [inAngle inWeight] [outAngle outWeight]``, see
:mod:`curves.formats.maya`) into a :class:`~curves.model.Curve`.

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

Guarantees
    A fixed tangent's angle is in seconds and internal units, its weight the
    handle length in seconds, and computed tangents follow the rules above
    (``tests/test_formats_maya.py``: ``test_angle_is_in_seconds_and_internal_units``,
    ``test_weight_is_tangent_length_in_seconds``, ``test_computed_tangent_types``,
    ``test_tangent_angle_unit_of_a_curve``); a bad key raises naming the line,
    channel and key (``test_bad_keys_name_line_and_channel``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from common.errors import ToonfaceError
from curves.model import NONWEIGHTED, Curve, Key

__all__ = ["COMPUTED_TYPES", "TANGENT_NAMES", "parse_flag", "parse_float", "parse_keys"]

COMPUTED_TYPES = ("spline", "clamped", "plateau", "auto", "fast", "slow")
TANGENT_NAMES = ("fixed", "linear", "flat", "step", "stepnext", *COMPUTED_TYPES)


def parse_float(tok: str, path: Path, line: int, what: str) -> float:
    """``tok`` as a finite float, else an error naming the line and ``what``."""
    try:
        v = float(tok)
    except ValueError:
        raise ToonfaceError(f"line {line}: {what} {tok!r} is not a number", path=path) from None
    if not math.isfinite(v):
        raise ToonfaceError(f"line {line}: {what} {tok!r} is not finite", path=path)
    return v


def parse_flag(tok: str, path: Path, line: int, what: str) -> bool:
    """``tok`` as a 0/1 flag, else an error naming the line and ``what``."""
    if tok not in ("0", "1"):
        raise ToonfaceError(f"line {line}: {what} must be 0 or 1, got {tok!r}", path=path)
    return tok == "1"


def _computed_slope(kind: str, t: list[float], v: list[float], i: int) -> float:
    """Slope at key ``i`` of a tangent type Maya computes itself (module docstring)."""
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


def parse_keys(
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
    """One curve's key lines as a :class:`~curves.model.Curve` (the mapping is the module docstring's).

    ``stepnext`` keys are appended to ``approximated``; a malformed key, an
    unknown tangent type, a vertical tangent or a key time not after the
    previous one raises naming the line, channel and key
    (``tests/test_formats_maya.py``, ``test_bad_keys_name_line_and_channel``).
    """
    raw = []
    for i, (line, tok) in enumerate(rows):
        where = f"channel {name!r} key {i}:"
        if not has_breakdown and len(tok) >= 6:  # animVersion 1.0 keys have no breakdown flag
            tok = [*tok[:6], "0", *tok[6:]]
        if len(tok) < 7:
            raise ToonfaceError(f"line {line}: {where} a key needs at least 7 fields", path=path)
        t = parse_float(tok[0], path, line, f"{where} time") * per_frame
        val = parse_float(tok[1], path, line, f"{where} value")
        itype, otype = tok[2], tok[3]
        for ty in (itype, otype):
            if ty not in TANGENT_NAMES:
                raise ToonfaceError(f"line {line}: {where} unknown tangent type {ty!r}", path=path)
        parse_flag(tok[4], path, line, f"{where} tanLock")
        parse_flag(tok[5], path, line, f"{where} weightLock")
        breakdown = parse_flag(tok[6], path, line, f"{where} breakdown")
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
                parse_float(rest[0], path, line, f"{where} in angle") * angle_rad,
                parse_float(rest[1], path, line, f"{where} in weight"),
            )
            rest = rest[2:]
        if otype == "fixed":
            fixed_out = (
                parse_float(rest[0], path, line, f"{where} out angle") * angle_rad,
                parse_float(rest[1], path, line, f"{where} out weight"),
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
