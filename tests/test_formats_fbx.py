"""FBX ASCII curves: the ufbx Maya scenes, checked against the FBX SDK's own comment lines; bad input."""

from __future__ import annotations

import re

import pytest
from hypothesis import HealthCheck, given, settings

from common.errors import ToonfaceError
from curves.formats import read_take
from tests.fuzzing import AT, CUT, JUNK, read_damaged

UFBX = "ufbx-maya-curves"


def sdk_comments(text):
    """The FBX SDK writes each curve's flags and tangent data a second time as readable comments."""
    flags = [ln.split(":", 1)[1] for ln in text.splitlines() if ln.strip().startswith(";KeyAttrFlags:")]
    data = [ln.split(":", 1)[1] for ln in text.splitlines() if ln.strip().startswith(";KeyAttrDataFloat:")]
    refs = re.findall(r"KeyAttrRefCount: \*\d+ \{\s*a: ([\d,]+)", text)
    out = []
    for f, d, r in zip(flags, data, refs, strict=True):
        counts = [int(x) for x in r.split(",")]
        entries = [dict((kv.split(":")[0].strip(), float(kv.split(":")[1])) for kv in grp.split(","))
                   for grp in d.split(";")]  # fmt: skip
        per_key = []
        for fl, ent, n in zip([x.strip() for x in f.split(",")], entries, counts, strict=True):
            per_key += [(fl, ent)] * n
        out.append(per_key)
    return out


@pytest.mark.parametrize(
    "name, channels, fps",
    [
        ("maya_interpolation_modes_7500_ascii.fbx", ["pCube1.translateX"], 24.0),
        ("maya_anim_interpolation_7700_ascii.fbx", ["pCube1.translateX"], 30.0),
        ("maya_keyframe_spacing_7700_ascii.fbx", ["pCube1.translateX"], 120.0),
        ("maya_tangent_clamped_7700_ascii.fbx", ["pCube1.translateX"], 24.0),
        (
            "maya_anim_linear_7700_ascii.fbx",
            ["pCube1.translateX", "pCube1.translateY", "pCube1.translateZ"],
            24.0,
        ),
        ("maya_blend_shape_cube_7700_ascii.fbx", ["Squish.TopH", "Squish.TopV"], 24.0),
        ("maya_blend_inbetween_7500_ascii.fbx", ["KeyBlend.LiftTop", "KeyBlend.MoveToSide"], 24.0),
    ],
)
def test_ufbx_scene_matches_the_sdk_comments(external, name, channels, fps):
    path = external / UFBX / name
    tk = read_take(path)
    assert sorted(tk.channels) == sorted(channels) and tk.fps == fps
    comments = sdk_comments(path.read_text())
    # curves appear in the file in object order; match each comment block to the curve with its key count
    for per_key in comments:
        curve = next(c for c in tk.curves.values() if len(c) == len(per_key))
        for i, (fl, ent) in enumerate(per_key[:-1]):
            k, nxt = curve.keys[i], curve.keys[i + 1]
            kind = fl.split("|")[0]
            assert k.interpolation == {"Cubic": "bezier", "Linear": "linear", "Constant": "constant"}[kind]
            if kind == "Cubic" and "RightSlope" in ent and "TangeantUser" in fl:
                assert k.out_slope * fps == pytest.approx(ent["RightSlope"], abs=1e-4)
                assert nxt.in_slope * fps == pytest.approx(ent["NextLeftSlope"], abs=1e-4)
                if "WeightedRight" in fl:
                    assert k.out_weight == pytest.approx(ent["RightWeight"], abs=1e-4)
                if "WeightedNextLeft" in fl:
                    assert nxt.in_weight == pytest.approx(ent["NextLeftWeight"], abs=1e-4)


def test_clamped_auto_tangents_are_flat_at_holds_and_extremes(external):
    c = read_take(external / UFBX / "maya_tangent_clamped_7700_ascii.fbx")["pCube1.translateX"]
    v = c.values
    for i in range(1, len(c) - 1):
        k = c.keys[i]
        if k.tangent_type == "auto_clamped" and not min(v[i - 1], v[i + 1]) < v[i] < max(v[i - 1], v[i + 1]):
            assert k.in_slope == 0.0 and k.out_slope == 0.0
    assert c.keys[0].out_slope == 0.0 and abs(c.evaluate(c.times) - v).max() < 1e-12


def test_constant_next_is_reported(external):
    tk = read_take(external / UFBX / "maya_interpolation_modes_7500_ascii.fbx")
    assert len(tk.meta["fbx"]["approximated"]) == 2
    c = tk["pCube1.translateX"]
    assert c.evaluate(85.0) == pytest.approx(c.keys[8].value)  # held


def _scene(external):
    return (external / UFBX / "maya_tangent_clamped_7700_ascii.fbx").read_text()


@pytest.mark.parametrize(
    "edit, what",
    [
        (lambda s: s[: len(s) // 2], "truncated"),
        (lambda s: re.sub(r"(KeyValueFloat: \*7 \{\s*a: [^\n]*),[^,\n]+\n", r"\1\n", s), "key times but"),
        (
            lambda s: re.sub(r"(KeyAttrRefCount: \*\d+ \{\s*a: )(\d+)", lambda m: m.group(1) + "99", s),
            "refcounts",
        ),
        (lambda s: re.sub(r"(KeyTime: \*7 \{\s*a: )(\d+),(\d+)", r"\1\3,\2", s), "does not come after"),
        (lambda s: s.replace("Connections:", "Connectionz:"), "no Objects or Connections"),
        (
            lambda s: s.replace('"TimeMode", "enum", "", "",11', '"TimeMode", "enum", "", "",77'),
            "unknown TimeMode 77",
        ),
        (lambda s: "Kaydara FBX Binary  \x00" + s, "binary FBX"),
        (lambda s: s.replace("KeyVer: 4009", "KeyVer: @@"), "cannot read '@@"),
    ],
)
def test_bad_fbx_names_what_is_wrong(external, tmp_path, edit, what):
    p = tmp_path / "bad.fbx"
    p.write_text(edit(_scene(external)))
    with pytest.raises(ToonfaceError, match=r"bad\.fbx") as e:
        read_take(p)
    assert what in str(e.value)


def fuzz_source(tmp_path):
    from tests.conftest import EXTERNAL

    path = EXTERNAL / UFBX / "maya_interpolation_modes_7500_ascii.fbx"
    if not path.is_file():
        pytest.skip("real data folder not present")
    return path.read_bytes()


FUZZ_SUFFIX = ".fbx"


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=CUT, junk=JUNK, at=AT)
def test_fuzzed_file_raises_only_toonface_error(tmp_path, cut, junk, at):
    read_damaged(fuzz_source(tmp_path), FUZZ_SUFFIX, tmp_path, cut, junk, at)
