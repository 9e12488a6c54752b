"""stylize.evaluate and ``toonface evaluate``: each measure on curves whose answer is known."""

from __future__ import annotations

import json

import numpy as np
import pytest

from common.errors import ToonfaceError
from curves.formats import write_take
from curves.model import Curve, Take
from data_schema.evaluate import SCHEMA_PATH, Evaluation, evaluate_json_schema
from protocol.cli import main as toonface
from stylize.evaluate import evaluate_outputs, jitter, lr_excess
from stylize.synthetic import keyed_take, load_database

T = np.arange(61.0)


def _take(**channels: np.ndarray) -> Take:
    return Take({n: Curve.from_samples(n, v) for n, v in channels.items()}, 30.0)


def test_jitter_is_the_rms_second_difference():
    assert jitter(0.3 * T + 1) == pytest.approx(0.0, abs=1e-12)
    alt = 0.01 * (-1.0) ** T
    assert jitter(alt) == pytest.approx(0.04)  # +a -a +a: second difference 4a


def test_lr_asymmetry_is_beyond_the_mocap_own():
    base = np.sin(T / 9)
    mocap = {"eyeBlinkLeft": base, "eyeBlinkRight": base + 0.02, "jawOpen": base}
    same = lr_excess(mocap, mocap)
    assert same == {"eyeBlinkLeft": 0.0, "eyeBlinkRight": 0.0}
    out = dict(mocap, eyeBlinkLeft=base + 0.12)
    assert lr_excess(out, mocap)["eyeBlinkRight"] == pytest.approx(0.10 - 0.02)  # 0.10 apart, 0.02 of it own


def test_measures_of_a_known_output():
    base = np.sin(T / 9)
    mocap = _take(eyeBlinkLeft=base, eyeBlinkRight=base, jawOpen=0.5 + 0.5 * base)
    shifted = _take(eyeBlinkLeft=base + 0.1, eyeBlinkRight=base, jawOpen=0.5 + 0.5 * base)
    shifted.meta["matched_spans"] = {"eyeBlinkLeft": [[0.0, 30.0]], "eyeBlinkRight": [], "jawOpen": [[0, 60]]}
    shifted.meta["stylized"] = "distance"
    ev = evaluate_outputs(mocap, [mocap], [("same", mocap), ("shifted", shifted)])
    same, sh = ev.results
    assert same.rms == 0 and same.max_dev == 0 and same.lr_asymmetry == 0 and same.coverage is None
    assert same.style_distance == 0.0  # the mocap as its own library
    assert sh.channels["eyeBlinkLeft"].max_dev == pytest.approx(0.1)
    assert sh.rms == pytest.approx(np.sqrt(0.01 / 3))
    assert sh.lr_asymmetry == pytest.approx(0.1)
    assert sh.channels["eyeBlinkLeft"].coverage == pytest.approx(31 / 61)
    assert sh.coverage == pytest.approx((31 / 61 + 0 + 1) / 3)
    assert sh.method == "distance" and sh.reduction == 0.0


def test_outputs_of_another_take_and_an_empty_library_are_refused():
    mocap = _take(a=np.sin(T / 9), b=np.cos(T / 9))
    other = _take(a=np.sin(T / 9))
    short = Take({n: Curve.from_samples(n, c.values[:40]) for n, c in mocap.curves.items()}, 30.0)
    for bad, needle in ((other, "channel 'b'"), (short, "spans frames 0-39")):
        with pytest.raises(ToonfaceError, match=needle):
            evaluate_outputs(mocap, [mocap], [("x.json", bad)])
    with pytest.raises(ToonfaceError, match="no keys"):
        evaluate_outputs(mocap, [Take({}, 30.0)], [("x.json", mocap)])


def test_cli_table_json_and_schema(tmp_path, capsys):
    mocap = keyed_take("anger", 3, 2.0)
    dense = Take(
        {
            n: Curve.from_samples(n, c.evaluate(np.arange(c.start, c.end + 1)))
            for n, c in mocap.curves.items()
        },
        mocap.fps,
    )
    m, o = write_take(dense, tmp_path / "mocap.json"), write_take(mocap, tmp_path / "keyed.json")
    lib = write_take(load_database().takes[0], tmp_path / "lib.json")
    assert toonface(["evaluate", "--mocap", str(m), "--library", str(lib), "--", str(o), str(m)]) == 0
    table = capsys.readouterr().out
    assert "keyed.json" in table and "style" in table and table.count("\n") >= 4
    assert toonface(["evaluate", str(o), "--mocap", str(m), "--library", str(lib), "--json"]) == 0
    doc = Evaluation.model_validate(json.loads(capsys.readouterr().out))
    assert doc.results[0].keys == mocap.key_count and doc.results[0].style_distance < 0.5
    empty = write_take(Take({}, 30.0), tmp_path / "empty.json")
    assert toonface(["evaluate", "--mocap", str(m), "--library", str(empty), "--", str(o)]) == 2
    assert "no keys" in capsys.readouterr().err
    assert toonface(["evaluate", "--mocap", str(m), "--library", str(lib), str(o)]) == 2  # o taken as library
    assert "put the outputs after --" in capsys.readouterr().err


def test_committed_schema_is_the_generated_one():
    assert json.loads(SCHEMA_PATH.read_text()) == evaluate_json_schema()
