"""Live Link Face / ARKit CSV (read).

A Live Link Face recording has one row per captured frame::

    Timecode,BlendShapeCount,EyeBlinkLeft,...,TongueOut,HeadYaw,...,RightEyeRoll
    00:32:09:07.867,61,0.0491,...

``Timecode`` is ``HH:MM:SS:FF.fff`` (frame ``FF`` plus a sub-frame fraction),
``BlendShapeCount`` the number of value columns that follow (61: the 52
ARKit blendshapes and yaw/pitch/roll of the head and both eyes).

Time base
    A row is placed on the frame its timecode names (``FF``, the sub-frame
    fraction is the phone clock's jitter against the timecode clock and is
    not a position).  Key times are frames from the first row (frame 0) at the
    take's fps.  The fps is not written in the file: it is the smallest
    common rate above the largest ``FF`` seen (60 for a typical take), unless
    given.  Frames the timecode skips are filled by linear interpolation of
    their neighbours and reported in ``take.meta["filled_frames"]`` (count)
    and ``take.meta["filled_at"]`` (frames).  Rows naming the frame of the
    previous row with a later sub-frame are merged (the first is kept,
    ``take.meta["merged_frames"]``); a timecode going backwards is an error.

Channels
    Named as ARKit names them (lower camel case: ``eyeBlinkLeft``,
    ``headYaw``, ``leftEyePitch``); dense linear keys, one per frame.
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path

import numpy as np

from stylize.errors import ToonfaceError
from stylize.formats._files import read_input_text
from stylize.model import Curve, Take

__all__ = ["ARKIT_SHAPES", "LIVELINK_ROTATIONS", "read_livelink"]

ARKIT_SHAPES: tuple[str, ...] = (
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft",
    "eyeSquintLeft", "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight",
    "eyeLookOutRight", "eyeLookUpRight", "eyeSquintRight", "eyeWideRight", "jawForward",
    "jawRight", "jawLeft", "jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthRight",
    "mouthLeft", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
    "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthPressLeft",
    "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
    "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft",
    "browOuterUpRight", "cheekPuff", "cheekSquintLeft", "cheekSquintRight", "noseSneerLeft",
    "noseSneerRight", "tongueOut",
)  # fmt: skip
LIVELINK_ROTATIONS: tuple[str, ...] = (
    "headYaw", "headPitch", "headRoll", "leftEyeYaw", "leftEyePitch", "leftEyeRoll",
    "rightEyeYaw", "rightEyePitch", "rightEyeRoll",
)  # fmt: skip
COMMON_RATES: tuple[int, ...] = (24, 25, 30, 48, 50, 60, 72, 90, 96, 100, 120, 240)
_TIMECODE = re.compile(r"^\s*(\d{1,2}):(\d{2}):(\d{2})[:;](\d{1,3})(\.\d+)?\s*$")


def _arkit_name(column: str) -> str:
    return column[:1].lower() + column[1:]


def _parse_timecode(text: str, row: int, path: Path) -> tuple[int, int, int, int, float]:
    m = _TIMECODE.match(text)
    if not m:
        raise ToonfaceError(f"row {row}: Timecode {text!r} is not HH:MM:SS:FF.fff", path=path)
    h, mi, s, f = (int(g) for g in m.groups()[:4])
    if mi >= 60 or s >= 60 or h >= 24:
        raise ToonfaceError(f"row {row}: Timecode {text!r} is out of range", path=path)
    return h, mi, s, f, float(m.group(5) or 0.0)


def _infer_fps(max_frame_field: int) -> int:
    for rate in COMMON_RATES:
        if rate > max_frame_field:
            return rate
    return max_frame_field + 1


def read_livelink(path: str | Path, fps: float | None = None, subframes: bool = False) -> Take:
    """Read a Live Link Face CSV take onto a uniform frame grid.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    fps : float, optional
        The timecode rate; inferred from the ``FF`` field when omitted.
    subframes : bool
        Place each row on the frame nearest to its full timecode ``FF.fff``
        instead of on ``FF``.  The phone's clock drifts against the
        timecode's, so a row stamped ``44.999`` is really frame 45: with
        ``subframes=True`` the real take has no gap (its "dropped" frame 218
        is such a label skip); the default follows the timecode's frame
        labels, as timecode-based tools do.

    Returns
    -------
    Take
        61 dense linear curves (52 blendshapes + 9 rotations), keys at frames
        ``0, 1, ...``, rig ``"arkit"``; ``meta`` holds ``source``,
        ``format``, ``timecode_start``, ``filled_frames``, ``filled_at``,
        ``merged_frames``.

    Raises
    ------
    ToonfaceError
        On a missing column, a malformed or truncated row, a non-numeric or
        non-finite value, or a timecode that goes backwards; the message
        names the file, the row (1 = header) and the column.
    """
    path = Path(path)
    text = read_input_text(path, "utf-8-sig")
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise ToonfaceError(f"not a readable CSV: {exc}", path=path) from None
    if not rows or not any(cell.strip() for cell in rows[0]):
        raise ToonfaceError("empty file: expected a Live Link Face header row", path=path)
    header = [h.strip() for h in rows[0]]
    if header[:2] != ["Timecode", "BlendShapeCount"]:
        raise ToonfaceError(
            "row 1: expected the columns to start with Timecode,BlendShapeCount, "
            f"got {','.join(header[:2])!r}",
            path=path,
        )
    names = [_arkit_name(h) for h in header[2:]]
    missing = [n[:1].upper() + n[1:] for n in ARKIT_SHAPES if n not in names]
    if missing:
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise ToonfaceError(f"row 1: missing column(s) {', '.join(missing[:5])}{more}", path=path)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup or "" in names:
        raise ToonfaceError(f"row 1: duplicate or empty column name(s) {dup or ['']}", path=path)
    ncol = len(header)
    body = [(i + 1, r) for i, r in enumerate(rows) if i > 0 and any(c.strip() for c in r)]
    if not body:
        raise ToonfaceError("no data rows after the header", path=path)

    stamps: list[tuple[int, int, int, int, float]] = []
    values = np.empty((len(body), ncol - 2))
    for j, (row, cells) in enumerate(body):
        if len(cells) != ncol:
            raise ToonfaceError(
                f"row {row}: {len(cells)} fields, the header has {ncol} (truncated or malformed row)",
                path=path,
            )
        stamps.append(_parse_timecode(cells[0], row, path))
        try:
            count = int(cells[1])
        except ValueError:
            raise ToonfaceError(
                f"row {row}: BlendShapeCount {cells[1]!r} is not an integer", path=path
            ) from None
        if count != ncol - 2:
            raise ToonfaceError(
                f"row {row}: BlendShapeCount is {count} but the header has {ncol - 2} value columns",
                path=path,
            )
        for c in range(2, ncol):
            try:
                v = float(cells[c])
            except ValueError:
                raise ToonfaceError(
                    f"row {row}, column {header[c]}: {cells[c]!r} is not a number", path=path
                ) from None
            if not math.isfinite(v):
                raise ToonfaceError(
                    f"row {row}, column {header[c]}: value {cells[c]!r} is not finite", path=path
                )
            values[j, c - 2] = v

    max_ff = max(st[3] for st in stamps)
    rate = _infer_fps(max_ff) if fps is None else fps
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise ToonfaceError(f"fps must be a positive number, got {rate!r}", path=path)
    if max_ff >= rate:
        raise ToonfaceError(f"Timecode frame field reaches {max_ff}, impossible at {rate:g} fps", path=path)
    day = 24 * 3600 * rate
    label = np.array([((h * 60 + mi) * 60 + s) * rate + f for h, mi, s, f, _ in stamps], dtype=float)
    sub = np.array([st[4] for st in stamps])
    if subframes:
        label = np.floor(label + sub + 0.5)
        sub = np.arange(sub.size, dtype=float)  # two rows rounding onto one frame merge, in file order
    # A recording may run through midnight; the timecode then wraps to 00:00:00:00.
    wraps = np.concatenate([[0.0], np.cumsum(np.diff(label) < -day / 2)])
    label = label + wraps * day

    keep = [0]
    merged = 0
    for j in range(1, len(body)):
        prev = keep[-1]
        if label[j] > label[prev]:
            keep.append(j)
        elif label[j] == label[prev] and sub[j] > sub[prev]:
            merged += 1
        else:
            raise ToonfaceError(
                f"row {body[j][0]}: Timecode {body[j][1][0].strip()} does not come after row "
                f"{body[prev][0]}'s {body[prev][1][0].strip()} (times must increase)",
                path=path,
            )
    frames = label[keep] - label[0]
    vals = values[keep]
    grid = np.arange(np.floor(frames[-1] + 0.5) + 1.0)
    filled = np.setdiff1d(grid, frames)
    dense = np.column_stack([np.interp(grid, frames, vals[:, c]) for c in range(vals.shape[1])])

    curves = {n: Curve.from_samples(n, dense[:, c], start=0.0, step=1.0) for c, n in enumerate(names)}
    h, mi, s, f, fr = stamps[0]
    meta = {
        "source": str(path),
        "format": "livelink",
        "timecode_start": f"{h:02d}:{mi:02d}:{s:02d}:{f:02d}{f'{fr:.3f}'[1:] if fr else ''}",
        "filled_frames": int(filled.size),
        "filled_at": [int(x) for x in filled[:1000]],
        "merged_frames": merged,
        "time_base": "subframe" if subframes else "timecode frame",
    }
    return Take(curves, fps=float(rate), rig="arkit", meta=meta)
