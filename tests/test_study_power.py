"""protocol.power: the design's calibration under the null, its power against pingouin, and its bad input.

The null: every condition shows the same clip (the properties of one
measured take, given to every clip), the paper's experiment-1 design (18
participants, 7 female, 5 animation types x 2 emotions, type-3 mixed ANOVA,
Greenhouse-Geisser); over 4,000 simulated studies each effect's rejection
rate at .05 must be within .05 +/- .015 (4.4 Monte Carlo standard errors).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from data_schema.clip_properties import ClipProperties, PropertiesFile
from protocol.cli import main
from protocol.config import load_config
from protocol.power import PowerDesign, cell_means_power, design_from_config, null_calibration, observer_power

CONDITIONS = ("artist", "mocap", "distance", "sax", "hmm")
EMOTIONS = ("anger", "happiness")


def _props(values) -> PropertiesFile:
    """One clip per condition, emotion and example; ``values(condition, emotion, example)`` its properties."""
    clips = [
        ClipProperties(clip_id=f"{e}-{c}-{x}", condition=c, emotion=e, example=x, properties=values(c, e, x))
        for c in CONDITIONS
        for e in EMOTIONS
        for x in (1, 2)
    ]
    return PropertiesFile(clips=clips)


@pytest.fixture(scope="module")
def one_clip() -> dict[str, float | None]:
    """The measured properties of one synthetic keyed take: the clip every condition shows."""
    from curves.takes import split_channels
    from protocol.clip_properties import measure_clip
    from stylize.database import default_database
    from stylize.style import style_features
    from stylize.synthetic import keyed_take, performance_take

    take, mocap = keyed_take("anger", 5, 2.0), performance_take("anger", 5, 2.0)
    sty, _ = split_channels(take, ["brow*", "eye*", "cheek*", "nose*"], ["jaw*", "mouth*"])
    props = measure_clip(take, sty, style_features(default_database().takes[:10]), mocap)
    return props | {"motion_energy": 0.01}


def test_the_design_rejects_at_alpha_when_every_condition_shows_the_same_clip(one_clip):
    """Uncorrected F (what the default tables print) and GG: each effect rejects at about alpha.

    Under the null every clip is the same, so the observer's cells are
    exchangeable (compound symmetry) and the GG epsilon's estimate, biased below
    its true 1, makes the GG test of the 5-level animation type conservative:
    0.035 at 18 participants (0.0348 +/- 0.0013 over 20,000 studies), at the
    lower edge of .05 +/- .015; the two-level emotion and the sex effect are
    untouched by GG.  So the GG band here is [.025, .065], the others .05 +/- .015.
    """
    from dataclasses import replace

    config, _, _ = load_config(None)
    design = design_from_config(config)
    assert design.within == {"condition": list(CONDITIONS), "emotion": list(EMOTIONS)}
    assert design.between == "sex" and design.correction == "gg" and round(design.share * 18) == 7
    props = _props(lambda c, e, x: dict(one_clip))
    pv = {
        corr: null_calibration(replace(design, correction=corr), config.simulation.model, props, 18, 4000, 3)
        for corr in ("none", "gg")
    }
    for q in design.questions:
        for effect in ("condition", "emotion", "sex"):
            rate = float(np.mean(pv["none"][(q, effect)] < 0.05))
            assert 0.035 <= rate <= 0.065, (q, effect, "uncorrected", rate)
            rate = float(np.mean(pv["gg"][(q, effect)] < 0.05))
            low = 0.025 if effect == "condition" else 0.035
            assert low <= rate <= 0.065, (q, effect, "GG", rate)
        # the p values are uniform, not just right at .05
        p = pv["none"][(q, "condition")]
        assert abs(np.mean(p < 0.2) - 0.2) < 0.03 and abs(np.mean(p < 0.5) - 0.5) < 0.04


def test_the_same_observer_sees_clips_that_differ(one_clip):
    """The calibration could not pass by an observer blind to the clips: jittery SAX clips are found."""
    config, _, _ = load_config(None)
    design = design_from_config(config)

    def values(c, e, x):
        return one_clip | {"log_jitter": one_clip["log_jitter"] + (1.0 if c == "sax" else 0.0)}

    from protocol.power import observer_z

    z = observer_z(design, config.simulation.model, _props(values))
    rows = observer_power(design, config.simulation.model, z, [10, 18], 400, 1)
    power = {(r["question"], r["effect"], r["participants"]): r["power"] for r in rows}
    assert power[("appealing", "condition", 18)] > 0.9
    assert power[("appealing", "condition", 10)] <= power[("appealing", "condition", 18)]
    assert power[("message", "condition", 18)] < 0.1  # the message question does not weigh jitter


@pytest.mark.parametrize(("means", "n"), [((0.0, 0.2, 0.4, 0.6), 16), ((0.0, 0.0, 0.3, 0.5), 24)])
def test_one_way_within_power_agrees_with_pingouin(means, n):
    pingouin = pytest.importorskip("pingouin")
    sd, corr = 1.0, 0.5
    design = PowerDesign(within={"condition": ["a", "b", "c", "d"]}, between=None, correction="none")
    f = np.std(means) / sd
    want = pingouin.power_rm_anova(eta_squared=f**2 / (1 + f**2), m=4, n=n, corr=corr)
    rows = cell_means_power(design, means, sd, corr, [n], reps=2000, seed=11)
    (row,) = rows
    assert row["effect"] == "condition" and row["participants"] == n
    assert abs(row["power"] - want) <= 0.03, (row["power"], want)
    assert 0.3 < want < 0.95  # a point where power says something


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_study_power_json_table_and_plot(tmp_path, capsys, one_clip):
    props = tmp_path / "clips" / "properties.json"
    props.parent.mkdir()

    def values(c, e, x):
        return one_clip | {"range": one_clip["range"] * (0.5 if c == "hmm" else 1.0)}

    props.write_text(_props(values).to_json(), encoding="utf-8")
    manifest = props.parent / "manifest.json"
    argv = ["study", "power", "--clips", str(manifest), "--participants", "10,18", "--reps", "200"]
    code, out, err = _run(capsys, [*argv, "--json", "--plot", str(tmp_path / "power.png")])
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == {"design", "alpha", "reps", "effects"} and doc["reps"] == 200 and doc["alpha"] == 0.05
    assert doc["design"]["within"]["condition"] == list(CONDITIONS)
    assert {e["participants"] for e in doc["effects"]} == {10, 18}
    assert all(set(e) >= {"effect", "participants", "power", "mc_se"} for e in doc["effects"])
    expr = {
        e["participants"]: e["power"]
        for e in doc["effects"]
        if e["question"] == "expressive" and e["effect"] == "condition"
    }
    assert expr[18] > 0.5  # halved range: the expressiveness question sees it
    assert (tmp_path / "power.png").stat().st_size > 10_000
    code, out, err = _run(capsys, argv)
    assert code == 0 and "n=10" in out and "n=18" in out and "appealing" in out
    given = ["--cell-means", "4,4,4.4,4,3.8", "--sd", "1", "--corr", "0.5", "--json"]
    code, out, err = _run(capsys, ["study", "power", "--participants", "12", "--reps", "100", *given])
    assert code == 0, err
    assert {e["question"] for e in json.loads(out)["effects"]} == {"given"}


@pytest.mark.parametrize(
    ("edit", "args", "says"),
    [
        (("appealing = { log_jitter", "appealing = { smoothness"), [], "cannot measure 'smoothness'"),
        (
            ("thresholds = [-2.5, -1.5, -0.5, 0.5", "thresholds = [-2.5, -1.5, 0.5, -0.5"),
            [],
            "must be increasing",
        ),
        (None, ["--participants", "1"], "below the 2 groups"),
        (None, ["--reps", "50"], "--reps 50 is below 100"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, edit, args, says):
    """A config edit of the default protocol (or a bad option): one line, exit 2."""
    from protocol.config import default_dir

    text = (default_dir() / "protocol.toml").read_text(encoding="utf-8")
    if edit is not None:
        assert edit[0] in text
        text = text.replace(edit[0], edit[1])
    cfg = tmp_path / "protocol.toml"
    cfg.write_text(text, encoding="utf-8")
    for f in default_dir().iterdir():
        if f.suffix == ".csv":
            (tmp_path / f.name).write_bytes(f.read_bytes())
    argv = ["study", "power", "--protocol", str(cfg), "--cell-means", "1,2,3,4,5", "--participants", "18",
            "--reps", "100", *args]  # fmt: skip
    code, out, err = _run(capsys, argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and says in err, err
