"""The protocol's tables follow the clips: the study's model observers, measured clips, Table 1.

The path of ``protocol run`` from the study stage on: each clip's take is
measured (``protocol.clip_properties.measure_clips``, what the study stage
runs), simulated participants rate the clips headless (``study simulate``,
the real trial loop and store), and ``analysis.make_tables`` writes Table 1.

- Every condition shows the same clip (of each emotion and example): the
  observers cannot tell the conditions apart and Table 1 has no
  animation-type effect worth the name (p of every question's animation
  type above 0.001: a true null falls below it once in a thousand).
- The SAX clips are degraded by the mocap's kind of jitter (frame-by-frame
  noise on the stylized channels): their jitter rises, so their appeal falls
  (the model: appeal falls with jitter) and Table 1 says so, with SAX the
  least appealing; the message question, which does not weigh jitter, moves less.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from curves.formats import write_take
from curves.model import Curve, Key, Take
from tests.study_clips import make_clip_set

CONDITIONS = ["artist", "mocap", "distance", "sax", "hmm"]
STYLIZED = ["brow*", "eye*", "cheek*", "nose*"]
PROTOCOL = """\
seed = 11

[study]
fullscreen = false

[simulation]
participants = 10
female = 4
refined_participants = 4
refined_female = 2
window_participants = 0
"""


def _jittered(take: Take, channels: list[str], sd: float, seed: int) -> Take:
    """``take`` with a key on every frame, N(0, sd) added on ``channels``: dense, jittery, mocap-like."""
    rng = np.random.default_rng(seed)
    frames = take.start + np.arange(round(take.end - take.start) + 1, dtype=float)
    curves = {}
    for name, c in take.curves.items():
        v = c.evaluate(frames)
        if name in channels:
            v = v + rng.normal(0, sd, v.size)
            curves[name] = Curve(
                name,
                [Key(float(t), float(x), interpolation="linear") for t, x in zip(frames, v, strict=True)],
            )
        else:
            curves[name] = c
    return Take(curves, fps=take.fps, rig=take.rig, meta=dict(take.meta))


def _study(root, degrade: str | None):
    """Clips, their properties, 10 simulated participants, Table 1: (properties, summary, ANOVAs, folder)."""
    from analysis.tables import make_tables
    from curves.takes import split_channels
    from protocol.clip_properties import measure_clips
    from study.simulate import simulate_participants
    from stylize.database import default_database
    from stylize.synthetic import keyed_take

    manifest = make_clip_set(root / "clips", CONDITIONS, examples=2, frames=12, fps=24.0)
    (root / "takes").mkdir()
    stim = []
    base = {(e, x): keyed_take(e, 40 + x, 1.0, fps=24) for e in ("anger", "happiness") for x in (1, 2)}
    for c in CONDITIONS:
        for (e, x), take in base.items():
            cid = f"{e}-{c}-{x}"
            if c == degrade:
                sty, _ = split_channels(take, STYLIZED, ["jaw*", "mouth*"])
                take = _jittered(take, sty, 0.03, seed=x)
            write_take(take, root / "takes" / f"{cid}.json")
            stim.append(
                {"clip_id": cid, "take": f"takes/{cid}.json", "condition": c, "emotion": e, "example": x}
            )
    (root / "stimuli.json").write_text(
        json.dumps({"schema": "toonface.stimuli/1", "clips": stim}), encoding="utf-8"
    )
    props = measure_clips(root / "stimuli.json", manifest, STYLIZED, ["jaw*", "mouth*"],
                          library=default_database().takes[:20], library_name="20 Noto faces")  # fmt: skip
    (manifest.parent / "properties.json").write_text(props.to_json(), encoding="utf-8")
    (root / "protocol.toml").write_text(PROTOCOL, encoding="utf-8")
    simulate_participants(root / "protocol.toml", manifest, root / "responses", jobs=1)
    (root / "tables").mkdir()
    summary = make_tables(root / "responses", "unrefined", root / "tables")
    anova = {q: json.loads((root / "tables" / f"anova_{q}.json").read_text(encoding="utf-8"))
             for q in ("expressive", "appealing", "cartoony", "message")}  # fmt: skip
    return props, summary, anova, root / "tables"


def _p(anova, q, effect="condition"):
    return next(e["p"] for e in anova[q]["effects"] if e["effect"] == effect)


@pytest.fixture(scope="module")
def null(tmp_path_factory):
    return _study(tmp_path_factory.mktemp("null"), None)


@pytest.fixture(scope="module")
def degraded(tmp_path_factory):
    return _study(tmp_path_factory.mktemp("degraded"), "sax")


def test_tables_stay_null_when_every_condition_shows_the_same_clip(null):
    props, _, anova, _ = null
    from data_schema.simulation import RatingModel
    from study.observer import standardize

    # the five conditions' clips measure the same (the artist clip has no mocap to be faithful to)
    same = {json.dumps({k: v for k, v in c.properties.items() if k != "rms_to_mocap"}, sort_keys=True)
            for c in props.clips if c.emotion == "anger" and c.example == 1}  # fmt: skip
    assert len(same) == 1
    z = standardize(props, RatingModel().properties_used())
    for c in props.clips:  # so the observer sees no difference between the conditions
        np.testing.assert_array_equal(z[c.clip_id], z[f"{c.emotion}-artist-{c.example}"])
    for q in anova:
        assert _p(anova, q) > 0.001, (q, _p(anova, q))


def test_tables_show_the_degraded_condition(null, degraded):
    props, summary, anova, tables = degraded
    jit = {
        c.condition: c.properties["log_jitter"]
        for c in props.clips
        if c.emotion == "anger" and c.example == 1
    }
    assert jit["sax"] > jit["artist"] + 0.5  # the degradation is what the observer measures
    assert _p(anova, "appealing") < 0.001
    ph = json.loads((tables / "posthoc_appealing_condition.json").read_text(encoding="utf-8"))
    means = {m["levels"]["condition"]: m["mean"] for m in ph["means"]}
    assert min(means, key=means.get) == "sax"
    assert max(v for c, v in means.items() if c != "sax") - means["sax"] > 0.5  # rating points
    rows = [r for r in summary["rows"] if r["question"] == "appealing" and r["effect"] == "condition"]
    text = rows[0]["Post hoc analysis"]  # the table's words: the four others most appealing, apart from SAX
    assert all(name in text for name in ("HMM", "distance measure", "artist-created", "motion-capture"))
    assert "SAX" not in text.split(" were rated most appealing")[0]
    # the tables change with the clips: appeal of the null run had no such effect
    assert _p(null[2], "appealing") > 0.001
