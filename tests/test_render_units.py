"""render/ without Blender: channel spelling, keys <-> F-curve arrays, timing, stimuli, CLI errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from common.errors import ToonfaceError, run_cli
from curves.model import Curve, Key, Take
from data_schema import stimuli
from curves import fcurves as K
from render.channels import ARKIT_BLENDSHAPES, CONTROLS, ROTATIONS, canonical_name, map_channels
from render.timing import clip_frame_count, clip_frame_times

# -- channel names --------------------------------------------------------------


def test_livelink_header_maps_onto_every_arkit_control(external: Path) -> None:
    """The real CSV spells names in PascalCase; all 52 shapes and 9 rotations must find their control."""
    with open(external / "livelinkface-jmtechart" / "MySlate_3_Jason_Millers_iPhone.csv") as fh:
        header = next(csv.reader(fh))
    columns = header[2:]
    cmap = map_channels(columns, CONTROLS)
    assert cmap.missing == []
    assert len(cmap.pairs) == 61
    assert set(cmap.pairs.values()) == set(ARKIT_BLENDSHAPES) | set(ROTATIONS)
    assert cmap.pairs["EyeBlinkLeft"] == "eyeBlinkLeft"
    assert cmap.pairs["LeftEyeYaw"] == "leftEyeYaw"


@pytest.mark.parametrize(
    "spelling",
    [
        "eyeBlinkLeft",
        "EyeBlinkLeft",
        "eyeBlink_L",
        "eyeBlink_l",
        "eyeBlink.L",
        "eye_blink_left",
        "EYE_BLINK_LEFT",
        "eyeBlinkL",
    ],
)
def test_side_spellings_agree(spelling: str) -> None:
    assert canonical_name(spelling) == canonical_name("eyeBlinkLeft")
    assert canonical_name(spelling) != canonical_name("eyeBlinkRight")


def test_words_ending_in_l_or_r_are_not_sides() -> None:
    # "jawForward", "mouthRollUpper" end in r but carry no side
    assert canonical_name("jawForward") == "jawforward"
    assert canonical_name("mouthRollUpper") == "mouthrollupper"
    assert canonical_name("mouthRollUpper") != canonical_name("mouthRollUppe_R")


def test_missing_and_explicit_channels_are_reported() -> None:
    cmap = map_channels(
        ["jawOpen", "browDownLeft", "madeUp"], ["JawOpen", "Angry"], {"browDownLeft": "Angry"}
    )
    assert cmap.pairs == {"jawOpen": "JawOpen", "browDownLeft": "Angry"}
    assert cmap.missing == ["madeUp"]
    cmap = map_channels(["browDownLeft"], ["JawOpen"], {"browDownLeft": "Angry"})
    assert cmap.missing == ["browDownLeft"]
    assert cmap.unused == ["JawOpen"]


# -- keys <-> F-curve arrays -------------------------------------------------------


def _random_curve(rng: np.random.Generator, n: int, name: str = "jawOpen", max_weight: float = 0.7) -> Curve:
    t = np.cumsum(rng.uniform(0.5, 9.0, n))
    interp = rng.choice(["bezier", "linear", "constant"], n)
    slopes = rng.normal(size=(n, 2))
    weights = rng.uniform(0.02, max_weight, (n, 2))
    keys = [
        Key(float(t[i]), float(rng.uniform(-1, 1)), str(interp[i]), *map(float, slopes[i]),  # type: ignore[arg-type]
            *map(float, weights[i]), tangent_type="free")
        for i in range(n)
    ]  # fmt: skip
    return Curve(name, keys)


def _assert_same_keys(a: Curve, b: Curve, tol: float) -> None:
    assert len(a) == len(b)
    for ka, kb in zip(a.keys, b.keys, strict=True):
        assert ka.interpolation == kb.interpolation
        for f in ("time", "value", "in_slope", "out_slope", "in_weight", "out_weight"):
            assert getattr(ka, f) == pytest.approx(getattr(kb, f), abs=tol, rel=tol), f


@pytest.mark.parametrize("seed", range(5))
def test_handles_invert_to_slopes_and_weights(seed: int) -> None:
    """float64 handle arrays give back the same slopes and weights (the conversion is exact)."""
    c = _random_curve(np.random.default_rng(seed), 15, max_weight=0.5)  # handles never overlap
    arr = K.fcurve_arrays(c)
    assert arr["co"].shape == (30,)
    assert set(arr["handle_left_type"]) == {0}  # FREE
    interp = [K.BLENDER_INTERPOLATION[i] for i in arr["interpolation"]]
    back = K.curve_from_fcurve(c.name, arr["co"], arr["handle_left"], arr["handle_right"], interp)
    _assert_same_keys(c, back, 1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_overlapping_handles_are_written_as_the_take_has_them(seed: int) -> None:
    """No resampling, no correction: the F-curve holds the take's own handles (Blender evaluates them)."""
    c = _random_curve(np.random.default_rng(seed), 15, max_weight=0.9)
    left, right = c.handles()
    arr = K.fcurve_arrays(c)
    np.testing.assert_array_equal(arr["handle_left"], left.ravel())
    np.testing.assert_array_equal(arr["handle_right"], right.ravel())
    interp = [K.BLENDER_INTERPOLATION[i] for i in arr["interpolation"]]
    back = K.curve_from_fcurve(c.name, arr["co"], arr["handle_left"], arr["handle_right"], interp)
    _assert_same_keys(c, back, 1e-9)


def test_float32_storage_comes_back_exact_only_through_the_record() -> None:
    c = _random_curve(np.random.default_rng(7), 12)
    arr = K.fcurve_arrays(c)
    f32 = {k: arr[k].astype(np.float32) for k in ("co", "handle_left", "handle_right")}
    interp = [K.BLENDER_INTERPOLATION[i] for i in arr["interpolation"]]
    plain = K.curve_from_fcurve(c.name, f32["co"], f32["handle_left"], f32["handle_right"], interp)
    err = max(abs(a.value - b.value) for a, b in zip(c.keys, plain.keys, strict=True))
    assert err > 1e-9  # float32 alone cannot hold the keys to 1e-9 ...
    rec = K.curve_record(c)
    exact = K.curve_from_fcurve(
        c.name, f32["co"], f32["handle_left"], f32["handle_right"], interp, record=rec
    )
    _assert_same_keys(c, exact, 0.0)  # ... the record can
    # an animator moves key 4: that key (and only it) is read from the F-curve
    moved = f32["co"].copy()
    moved[9] += np.float32(0.25)
    edited = K.curve_from_fcurve(c.name, moved, f32["handle_left"], f32["handle_right"], interp, record=rec)
    assert edited.keys[4].value == pytest.approx(c.keys[4].value + 0.25, abs=1e-6)
    assert [edited.keys[i] == c.keys[i] for i in range(len(c))].count(False) == 1


def test_easing_interpolation_is_refused_with_the_channel_named() -> None:
    c = _random_curve(np.random.default_rng(1), 3)
    arr = K.fcurve_arrays(c)
    with pytest.raises(ToonfaceError, match=r"jawOpen.*key 1.*SINE"):
        K.curve_from_fcurve(
            c.name, arr["co"], arr["handle_left"], arr["handle_right"], ["BEZIER", "SINE", "LINEAR"]
        )


def test_clip_frames_cover_the_take_at_any_rate() -> None:
    take = Take({"jawOpen": Curve.from_samples("jawOpen", np.zeros(61))}, fps=60.0)
    assert clip_frame_count(take) == 61
    assert clip_frame_count(take, 30.0) == 31
    t = clip_frame_times(take, 24.0)
    assert t[0] == 0 and t[-1] <= 60 and np.allclose(np.diff(t), 2.5)


# -- stimulus manifest ---------------------------------------------------------------


def test_committed_schema_matches_the_model() -> None:
    assert stimuli.SCHEMA_FILE.read_text(encoding="utf-8") == stimuli.schema_text()


def _write(tmp: Path, doc: object) -> Path:
    p = tmp / "stimuli.json"
    p.write_text(json.dumps(doc), encoding="utf-8")
    return p


CLIP = {"clip_id": "a-1", "take": "t.json", "condition": "mocap", "emotion": "anger", "example": 1}
GOOD = {"schema": "toonface.stimuli/1", "render": {"width": 64, "height": 64}, "clips": [CLIP]}


def test_manifest_defaults_and_paths(tmp_path: Path) -> None:
    m, base = stimuli.load_stimuli(_write(tmp_path, GOOD))
    assert m.render.engine == "workbench" and m.render.fps is None
    assert m.clips[0].rig == "toonface-head" and m.clips[0].audio is None
    assert stimuli.resolve(base, m.clips[0].take) == tmp_path.resolve() / "t.json"


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (lambda d: d["render"].update(width=65), "render.width"),
        (lambda d: d["render"].update(engine="povray"), "render.engine"),
        (lambda d: d["clips"][0].update(clip_id="bad id"), "clip 'bad id'"),
        (lambda d: d["clips"].append(dict(d["clips"][0])), "appears twice"),
        (lambda d: d["clips"][0].pop("take"), "clips.0.take"),
        (lambda d: d.update(schema="toonface.stimuli/9"), "schema"),
    ],
)
def test_bad_manifest_names_what_is_wrong(tmp_path: Path, change, words: str) -> None:
    doc = json.loads(json.dumps(GOOD))
    change(doc)
    with pytest.raises(ToonfaceError, match=r"stimuli\.json") as exc:
        stimuli.load_stimuli(_write(tmp_path, doc))
    assert words in str(exc.value)


# -- CLI: user errors exit 2 with one line, nothing written ---------------------------------


def test_cli_bad_manifest_exits_2_without_output(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from render.cli import main

    bad = tmp_path / "stimuli.json"
    bad.write_text("{not json", encoding="utf-8")
    out = tmp_path / "clips"
    assert run_cli(main, ["clips", "--manifest", str(bad), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "stimuli.json" in err[0] and "not valid JSON" in err[0]
    assert not out.exists()


def test_cli_unwritable_output_folder_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from render.cli import main

    blocker = tmp_path / "a-file"
    blocker.write_text("x", encoding="utf-8")
    stim = _write(tmp_path, GOOD)
    assert (
        run_cli(main, ["clips", "--manifest", str(stim), "--out", str(blocker / "clips"), "--no-progress"])
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "output folder" in err[0]


def test_cli_module_does_not_import_bpy() -> None:
    import subprocess
    import sys

    mods = "render.cli, render.clips, render.sheet, render.compare, render.blendio"
    code = f"import sys, {mods}; print('bpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
