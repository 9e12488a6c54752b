"""stylize.baselines: bridge (matching off), Blender's Decimate and the Cartoon Animation Filter."""

from __future__ import annotations

import json

import numpy as np
import pytest

from common.errors import ToonfaceError, run_cli
from curves.formats import read_take, write_take
from curves.model import Curve, Take
from stylize.baselines.cartoon import cartoon_curve
from stylize.pipeline import stylize
from stylize.synthetic import load_database, performance_take

CHANNELS = ["browDownLeft", "browDownRight", "jawOpen", "eyeBlinkLeft", "mouthSmileLeft"]
pytestmark = pytest.mark.blender


@pytest.fixture(scope="module")
def take() -> Take:
    return performance_take("anger", 5, 3.0).subset(CHANNELS)


def test_decimate_keeps_exactly_the_keys_asked_for_on_the_mocap_frames(take):
    want = {"browDownLeft": 5, "browDownRight": 9, "jawOpen": 23, "eyeBlinkLeft": 2, "mouthSmileLeft": 40}
    out, rep = stylize(take, load_database(), "decimate", keys=want)
    for name, n in want.items():
        c, m = out[name], take[name]
        assert len(c) == n == rep.channels[name].keys_out
        frames = np.round(c.times)
        assert np.array_equal(c.times, frames) and set(frames) <= set(np.round(m.times))
        assert c.values == pytest.approx(m.evaluate(c.times), abs=1e-6)  # kept keys are mocap keys (float32)
    assert rep.total.matches == 0 and "matched_spans" not in out.meta
    # more keys, closer to the mocap
    assert rep.channels["mouthSmileLeft"].rms < rep.channels["browDownLeft"].rms or np.ptp(
        take["browDownLeft"].values
    ) < np.ptp(take["mouthSmileLeft"].values)


def test_decimate_to_an_error_margin_stays_within_it(take):
    margin = 0.02
    _out, rep = stylize(take, load_database(), "decimate", error=margin)
    assert rep.total.max_dev <= margin * 1.05
    assert rep.total.keys_out < take.key_count / 3


def test_the_cartoon_filter_anticipates_and_overshoots_a_step_and_keeps_a_line():
    t = np.arange(121.0)
    step = Curve.from_samples("x", np.where(t < 60, 0.0, 1.0))
    y = cartoon_curve(step, 60.0, 0.1, 1.0).evaluate(t)
    assert y[45:59].min() < -0.1 and y[61:75].max() > 1.1  # anticipation before, overshoot after
    assert y[:20] == pytest.approx(0.0, abs=1e-9) and y[-20:] == pytest.approx(1.0, abs=1e-9)
    line = Curve.from_samples("x", 0.01 * t)
    z = cartoon_curve(line, 60.0, 0.1, 2.0).evaluate(t)
    assert z[30:-30] == pytest.approx(0.01 * t[30:-30], abs=1e-12)  # beyond 4 sigma of the held ends


def test_cartoon_is_decimated_to_the_same_key_count(take):
    out, rep = stylize(take, load_database(), "cartoon", keys=12)
    assert all(len(out[n]) == 12 for n in CHANNELS)
    assert rep.method == "cartoon" and rep.params["sigma"] == 0.1


def test_bridge_is_the_pipeline_with_every_channel_unmatched(take):
    db = load_database()
    bridged, rep = stylize(take, db, "bridge")
    unmatched, _ = stylize(take, db, "distance", threshold=1e-12)  # no match is close enough
    assert all(bridged[n].keys == unmatched[n].keys for n in CHANNELS)
    assert rep.total.matches == 0 and "matched_spans" not in bridged.meta


def test_cli_keys_like_and_bad_input(take, tmp_path, capsys):
    from stylize.cli import main

    src = write_take(take, tmp_path / "take.json")
    rep = tmp_path / "distance.report.json"
    assert run_cli(main, ["--take", str(src), "--out", str(tmp_path / "d.json"), "--report", str(rep)]) == 0
    out = tmp_path / "dec.json"
    argv = ["--take", str(src), "--method", "decimate", "--keys-like", str(rep), "--out", str(out)]
    assert run_cli(main, argv) == 0
    want = {n: f["keys_out"] for n, f in json.loads(rep.read_text())["channels"].items()}
    assert {n: len(c) for n, c in read_take(out).curves.items()} == want
    capsys.readouterr()
    for extra, needle in (
        (["--keys", "100000"], "has only"),
        (["--error", "0"], "error=0"),
        (["--error", "-1"], "error=-1"),
        ([], "needs a key count"),
    ):
        bad = tmp_path / "bad.json"
        code = run_cli(main, ["--take", str(src), "--method", "decimate", *extra, "--out", str(bad)])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and needle in err, (extra, err)
        assert not bad.exists()


def test_decimate_without_keys_or_error_is_an_error(take):
    with pytest.raises(ToonfaceError, match="needs a key count"):
        stylize(take, load_database(), "decimate")
