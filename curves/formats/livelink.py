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

Guarantees
    The real take loads with its one dropped frame filled, and with
    ``subframes=True`` without a gap (``tests/test_formats_livelink.py``,
    ``test_real_take_loads_with_its_dropped_frame_filled``,
    ``test_the_real_gap_is_a_timecode_label_skip``); gaps are filled linearly
    and counted (``test_gaps_are_filled_linearly_and_counted``), the fps is
    inferred from the frame field (``test_fps_inferred_from_frame_field``), and
    a bad or damaged file raises only :class:`~common.errors.ToonfaceError`
    naming the file, row and column (``test_bad_csv_names_file_row_and_column``,
    ``test_fuzzed_csv_raises_only_toonface_error``).

:func:`read_livelink` runs three steps: the header (columns, channel names,
missing ARKit shapes), the rows (timecodes and values), and the timecode grid
(the fps, each row's frame, merged rows, filled frames).
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from common.errors import ToonfaceError
from curves.arkit import ARKIT_SHAPES, LIVELINK_ROTATIONS
from curves.formats._files import read_input_text
from curves.model import Curve, Take

__all__ = ["ARKIT_SHAPES", "LIVELINK_ROTATIONS", "read_livelink"]

COMMON_RATES: tuple[int, ...] = (24, 25, 30, 48, 50, 60, 72, 90, 96, 100, 120, 240)
_TIMECODE = re.compile(r"^\s*(\d{1,2}):(\d{2}):(\d{2})[:;](\d{1,3})(\.\d+)?\s*$")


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
    header, names, body = _read_header(path)
    stamps, values = _read_rows(header, body, path)
    rate = _frame_rate(stamps, fps, path)
    label, sub = _frame_labels(stamps, rate, subframes)
    keep, merged = _ordered_rows(label, sub, body, path)
    filled, dense = _fill_grid(label[keep] - label[0], values[keep])
    curves = {n: Curve.from_samples(n, dense[:, c], start=0.0, step=1.0) for c, n in enumerate(names)}
    meta = {
        "source": str(path),
        "format": "livelink",
        "timecode_start": _timecode_text(stamps[0]),
        "filled_frames": int(filled.size),
        "filled_at": [int(x) for x in filled[:1000]],
        "merged_frames": merged,
        "time_base": "subframe" if subframes else "timecode frame",
    }
    return Take(curves, fps=float(rate), rig="arkit", meta=meta)


# -- header -------------------------------------------------------------------
def _read_header(path: Path) -> tuple[list[str], list[str], list[tuple[int, list[str]]]]:
    """The header's columns, the channel names, and the non-blank data rows as (row, cells).

    Guarantees the columns start with ``Timecode,BlendShapeCount``, every ARKit
    shape is present and no channel name is empty or repeated; rows are numbered
    from 1 (the header).  Checked by ``tests/test_formats_livelink.py``.
    """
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
    _check_names(names, path)
    body = [(i + 1, r) for i, r in enumerate(rows) if i > 0 and any(c.strip() for c in r)]
    if not body:
        raise ToonfaceError("no data rows after the header", path=path)
    return header, names, body


def _arkit_name(column: str) -> str:
    return column[:1].lower() + column[1:]


def _check_names(names: list[str], path: Path) -> None:
    """Raise unless every ARKit shape is a column and the names are unique and non-empty.

    The message names the missing columns, five at most and then how many more
    (``test_bad_csv_names_file_row_and_column``).
    """
    missing = [n[:1].upper() + n[1:] for n in ARKIT_SHAPES if n not in names]
    if missing:
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise ToonfaceError(f"row 1: missing column(s) {', '.join(missing[:5])}{more}", path=path)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup or "" in names:
        raise ToonfaceError(f"row 1: duplicate or empty column name(s) {dup or ['']}", path=path)


# -- rows ---------------------------------------------------------------------
_Stamp = tuple[int, int, int, int, float]


def _read_rows(
    header: list[str], body: list[tuple[int, list[str]]], path: Path
) -> tuple[list[_Stamp], NDArray[np.float64]]:
    """Each row's timecode and its values (one row per data row, one column per channel).

    Guarantees every row has the header's field count, an integer
    ``BlendShapeCount`` equal to the value columns, and finite numbers; an
    error names the file, the row and the column.  Checked by
    ``tests/test_formats_livelink.py``.
    """
    ncol = len(header)
    stamps: list[_Stamp] = []
    values = np.empty((len(body), ncol - 2))
    for j, (row, cells) in enumerate(body):
        if len(cells) != ncol:
            raise ToonfaceError(
                f"row {row}: {len(cells)} fields, the header has {ncol} (truncated or malformed row)",
                path=path,
            )
        stamps.append(_parse_timecode(cells[0], row, path))
        _check_count(cells[1], ncol - 2, row, path)
        for c in range(2, ncol):
            values[j, c - 2] = _value(cells[c], header[c], row, path)
    return stamps, values


def _parse_timecode(text: str, row: int, path: Path) -> _Stamp:
    """(hours, minutes, seconds, ``FF``, sub-frame fraction) of ``HH:MM:SS:FF.fff``.

    A malformed or out-of-range timecode raises naming the row
    (``test_bad_csv_names_file_row_and_column``).
    """
    m = _TIMECODE.match(text)
    if not m:
        raise ToonfaceError(f"row {row}: Timecode {text!r} is not HH:MM:SS:FF.fff", path=path)
    h, mi, s, f = (int(g) for g in m.groups()[:4])
    if mi >= 60 or s >= 60 or h >= 24:
        raise ToonfaceError(f"row {row}: Timecode {text!r} is out of range", path=path)
    return h, mi, s, f, float(m.group(5) or 0.0)


def _check_count(text: str, expected: int, row: int, path: Path) -> None:
    """Raise unless ``BlendShapeCount`` is the integer ``expected``."""
    try:
        count = int(text)
    except ValueError:
        raise ToonfaceError(f"row {row}: BlendShapeCount {text!r} is not an integer", path=path) from None
    if count != expected:
        raise ToonfaceError(
            f"row {row}: BlendShapeCount is {count} but the header has {expected} value columns",
            path=path,
        )


def _value(text: str, column: str, row: int, path: Path) -> float:
    """The cell as a finite float, else an error naming row and column."""
    try:
        v = float(text)
    except ValueError:
        raise ToonfaceError(f"row {row}, column {column}: {text!r} is not a number", path=path) from None
    if not math.isfinite(v):
        raise ToonfaceError(f"row {row}, column {column}: value {text!r} is not finite", path=path)
    return v


# -- timecode grid ------------------------------------------------------------
def _infer_fps(max_frame_field: int) -> int:
    """The smallest common rate above ``max_frame_field`` (else one above it)."""
    for rate in COMMON_RATES:
        if rate > max_frame_field:
            return rate
    return max_frame_field + 1


def _frame_rate(stamps: list[_Stamp], fps: float | None, path: Path) -> float:
    """``fps``, or the rate inferred from the largest ``FF``; raise if ``FF`` cannot occur at it.

    Checked by ``tests/test_formats_livelink.py``, ``test_fps_inferred_from_frame_field``.
    """
    max_ff = max(st[3] for st in stamps)
    rate = _infer_fps(max_ff) if fps is None else fps
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise ToonfaceError(f"fps must be a positive number, got {rate!r}", path=path)
    if max_ff >= rate:
        raise ToonfaceError(f"Timecode frame field reaches {max_ff}, impossible at {rate:g} fps", path=path)
    return rate


def _frame_labels(
    stamps: list[_Stamp], rate: float, subframes: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(frame each row is placed on, its tie-break order among rows on one frame).

    The frame is the timecode's ``FF`` (``subframes``: ``FF.fff`` rounded), a
    recording running through midnight continuing past 24 h; the order is the
    sub-frame fraction (``subframes``: the file order).  Checked by
    ``tests/test_formats_livelink.py``, ``test_the_real_gap_is_a_timecode_label_skip``.
    """
    day = 24 * 3600 * rate
    label = np.array([((h * 60 + mi) * 60 + s) * rate + f for h, mi, s, f, _ in stamps], dtype=float)
    sub = np.array([st[4] for st in stamps])
    if subframes:
        label = np.floor(label + sub + 0.5)
        sub = np.arange(sub.size, dtype=float)  # two rows rounding onto one frame merge, in file order
    # A recording may run through midnight; the timecode then wraps to 00:00:00:00.
    wraps = np.concatenate([[0.0], np.cumsum(np.diff(label) < -day / 2)])
    return label + wraps * day, sub


def _ordered_rows(
    label: NDArray[np.float64], sub: NDArray[np.float64], body: list[tuple[int, list[str]]], path: Path
) -> tuple[list[int], int]:
    """(indices of the rows kept, how many were merged into the row before them).

    A row on the previous kept row's frame with a later ``sub`` is merged (the
    first is kept); any other row not on a later frame is an error naming both
    rows' timecodes (``test_bad_csv_names_file_row_and_column``).
    """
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
    return keep, merged


def _fill_grid(
    frames: NDArray[np.float64], vals: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(the frames no row names, the values on frames ``0, 1, ...`` up to the last row's).

    Frames no row names are filled by linear interpolation of their neighbours,
    channel by channel (``tests/test_formats_livelink.py``,
    ``test_gaps_are_filled_linearly_and_counted``).
    """
    grid = np.arange(np.floor(frames[-1] + 0.5) + 1.0)
    filled = np.setdiff1d(grid, frames)
    dense = np.column_stack([np.interp(grid, frames, vals[:, c]) for c in range(vals.shape[1])])
    return filled, dense


def _timecode_text(stamp: _Stamp) -> str:
    """``HH:MM:SS:FF`` and the sub-frame fraction (``.fff``) when it is not 0."""
    h, mi, s, f, fr = stamp
    return f"{h:02d}:{mi:02d}:{s:02d}:{f:02d}{f'{fr:.3f}'[1:] if fr else ''}"
