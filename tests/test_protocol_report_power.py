"""protocol.report_power: the report's section on the model observers, the null calibration and power."""

from __future__ import annotations

import json

from data_schema.clip_properties import ClipProperties, PropertiesFile
from protocol.config import load_config
from protocol.report_power import observer_words, power_section, same_clip


def _props() -> PropertiesFile:
    clips = []
    for c in ("artist", "mocap", "distance", "sax", "hmm"):
        for e in ("anger", "happiness"):
            for x in (1, 2):
                p = {"style_distance": 0.3 if c == "artist" else 0.5,
                     "rms_to_mocap": None if c == "artist" else 0.01,
                     "log_jitter": -2.0 + (0.8 if c == "mocap" else 0.0) + 0.1 * x, "range": 0.2,
                     "lr_asymmetry": 0.02, "holds": 0.4 if c == "artist" else 0.05,
                     "motion_energy": 0.003}  # fmt: skip
                clips.append(
                    ClipProperties(clip_id=f"{e}-{c}-{x}", condition=c, emotion=e, example=x, properties=p)
                )
    return PropertiesFile(clips=clips)


def test_the_section_says_what_drives_each_question_and_shows_calibration_and_power(tmp_path):
    config, _, _ = load_config(None)
    words = observer_words(config.simulation.model)
    assert "appeal falls with jitter (log_jitter -0.5)" in words
    assert "rises with likeness to the artist library (style_distance -0.4)" in words
    assert "conveying the message rises with fidelity to the performance" in words
    assert "cartooniness rises with likeness to the artist library" in words and "rises with holds" in words
    (tmp_path / "properties.json").write_text(_props().to_json(), encoding="utf-8")
    s = power_section(config, tmp_path / "properties.json", tmp_path, reps=400)
    text = " ".join(b.text for b in s.blocks)
    assert "model observers, not people" in text and "No rating of the paper is in the model" in text
    tables = [b.rows for b in s.blocks if b.kind == "table"]
    calib, power = tables
    for row in calib[1:4]:  # condition, emotion, sex under the null
        assert 0.02 <= float(row[2].split()[0]) <= 0.08, row
    assert power[0] == ["question", "effect", "n=10", "n=18", "n=30", "n=50"]
    appeal = next(r for r in power if r[0] == "appeal" and r[1] == "condition")
    assert float(appeal[2]) <= float(appeal[5]) and float(appeal[5]) > 0.8  # mocap's jitter, artist's style
    for name in ("null_calibration.png", "power.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    doc = json.loads((tmp_path / "power.json").read_text(encoding="utf-8"))
    assert doc["reps"] == 400 and {e["participants"] for e in doc["effects"]} == {10, 18, 30, 50}


def test_same_clip_gives_every_clip_the_first_clips_properties():
    props = same_clip(_props())
    assert len({json.dumps(c.properties, sort_keys=True) for c in props.clips}) == 1
    assert [c.clip_id for c in props.clips] == [c.clip_id for c in _props().clips]


def test_without_properties_the_section_says_so(tmp_path):
    config, _, _ = load_config(None)
    s = power_section(config, tmp_path / "none.json", tmp_path)
    assert any("no power analysis" in b.text for b in s.blocks)
