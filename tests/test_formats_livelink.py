"""Live Link Face CSV: the real take, dropped frames, bad input, fuzzing."""

from __future__ import annotations

import csv
import io
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.errors import ToonfaceError
from curves.arkit import ARKIT_SHAPES, LIVELINK_ROTATIONS
from curves.formats import read_take
from curves.formats.livelink import read_livelink

TAKE = "livelinkface-jmtechart/MySlate_3_Jason_Millers_iPhone.csv"
HEADER = ["Timecode", "BlendShapeCount"] + [n[0].upper() + n[1:] for n in ARKIT_SHAPES + LIVELINK_ROTATIONS]


def make_csv(frames, rng, fps=60, start_s=10):
    """A synthetic Live Link CSV with rows on the given integer frames."""
    rows = [HEADER]
    values = rng.random((len(frames), 61))
    for f, v in zip(frames, values, strict=True):
        s, ff = divmod(start_s * fps + f, fps)
        m, s = divmod(s, 60)
        rows.append([f"01:{m:02d}:{s:02d}:{ff:02d}.{(f * 7) % 1000:03d}", "61", *(f"{x:.10f}" for x in v)])
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue(), values


def test_real_take_loads_with_its_dropped_frame_filled(external):
    path = external / TAKE
    tk = read_take(path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert len(tk.curves) == 61 and tk.fps == 60.0
    assert tk.channels[:2] == ["eyeBlinkLeft", "eyeLookDownLeft"] and "headYaw" in tk.channels
    assert tk.filled_frames == 1 and tk.meta["filled_at"] == [218]
    assert len(rows) - 1 + tk.filled_frames == len(tk["jawOpen"])
    # the file's own values, column by column, on the frames they name
    col = rows[0].index("JawOpen")
    v = tk["jawOpen"].values
    assert v[0] == float(rows[1][col]) and v[217] == float(rows[218][col]) and v[219] == float(rows[219][col])
    assert v[218] == pytest.approx((float(rows[218][col]) + float(rows[219][col])) / 2)
    assert tk.duration == pytest.approx((len(v) - 1) / 60)


def test_the_real_gap_is_a_timecode_label_skip(external):
    # the rows around frame 218 are stamped ...:44.999 then ...:46.000: one sample apart in time
    tk = read_livelink(external / TAKE, subframes=True)
    assert tk.filled_frames == 0 and len(tk["jawOpen"]) == 328 and tk.meta["merged_frames"] == 0


def test_gaps_are_filled_linearly_and_counted(tmp_path):
    rng = np.random.default_rng(1)
    frames = [0, 1, 2, 5, 6, 58, 59, 60, 61, 62, 63]
    text, values = make_csv(frames, rng)
    p = tmp_path / "take.csv"
    p.write_text(text)
    tk = read_livelink(p)
    assert tk.fps == 60.0 and tk.filled_frames == 2 + 51
    assert tk.meta["filled_at"][:3] == [3, 4, 7]
    c = tk["mouthSmileLeft"]
    col = ARKIT_SHAPES.index("mouthSmileLeft")
    np.testing.assert_allclose(c.evaluate(np.array(frames, float)), values[:, col], atol=1e-10)
    assert c.values[3] == pytest.approx(values[2, col] + (values[3, col] - values[2, col]) / 3)


def test_fps_inferred_from_frame_field(tmp_path):
    text, _ = make_csv(list(range(0, 70)), np.random.default_rng(2), fps=30)
    p = tmp_path / "take.csv"
    p.write_text(text)
    assert read_livelink(p).fps == 30.0
    with pytest.raises(ToonfaceError, match="impossible at 24 fps"):
        read_livelink(p, fps=24)


def _cell(lines, row, col, text):
    """``lines`` with the field ``col`` of ``lines[row]`` replaced."""
    cells = lines[row].split(",")
    cells[col] = text
    return [*lines[:row], ",".join(cells), *lines[row + 1 :]]


def _bad(tmp_path, edit):
    text, _ = make_csv(list(range(8)), np.random.default_rng(3))
    lines = text.splitlines()
    lines = edit(lines)
    p = tmp_path / "bad.csv"
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.mark.parametrize(
    "edit, what",
    [
        (lambda ls: [ls[0].replace(",JawOpen", ",Jaw0pen"), *ls[1:]], "row 1: missing column(s) JawOpen"),
        (lambda ls: [ls[0].replace("Timecode", "Time"), *ls[1:]], "row 1: expected the columns"),
        (lambda ls: [*ls[:-1], ls[-1][: len(ls[-1]) // 2]], "row 9: "),
        (lambda ls: _cell(ls, 3, 2, "nan"), "row 4, column EyeBlinkLeft: value 'nan' is not finite"),
        (lambda ls: _cell(ls, 5, 62, "-inf"), "row 6, column RightEyeRoll: value '-inf' is not finite"),
        (lambda ls: _cell(ls, 3, 19, "x0.1"), "row 4, column JawOpen: 'x0.1' is not a number"),
        (lambda ls: _cell(ls, 3, 19, ""), "row 4, column JawOpen: '' is not a number"),
        (lambda ls: [ls[0], ls[2], ls[1], *ls[3:]], "row 3: Timecode .* does not come after"),
        (lambda ls: _cell(ls, 1, 0, "01:00:10:0x"), "row 2: Timecode '01:00:10:0x' is not"),
        (lambda ls: [ls[0], ls[1].replace(",61,", ",60,"), *ls[2:]], "row 2: BlendShapeCount is 60"),
        (lambda ls: [ls[0]], "no data rows"),
        (lambda ls: [""], "empty file"),
    ],
)
def test_bad_csv_names_file_row_and_column(tmp_path, edit, what):
    p = _bad(tmp_path, edit)
    with pytest.raises(ToonfaceError, match=r"bad\.csv") as e:
        read_take(p)
    assert re.search(what if ".*" in what else re.escape(what), str(e.value))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    cut=st.integers(min_value=0, max_value=6000),
    junk=st.text(alphabet=',.:;\n\r"-0123456789eEnaifNI \t', max_size=12),
)
def test_fuzzed_csv_raises_only_toonface_error(tmp_path, cut, junk):
    text, _ = make_csv(list(range(6)), np.random.default_rng(4))
    p = tmp_path / "f.csv"
    p.write_text(text[:cut] + junk + text[cut + len(junk) :])
    try:
        tk = read_livelink(p)
    except ToonfaceError:
        return
    assert len(tk.curves) >= 52
