"""glTF 2.0: exact Hermite <-> Bezier, round trips, the real .glb/.vrma files, bad input."""

from __future__ import annotations

import json
import struct

import numpy as np
import pygltflib
import pytest
from hypothesis import HealthCheck, given, settings

from common.errors import ToonfaceError
from curves.formats import read_take, write_take
from curves.formats._gltf_spline import BAKE_TOL
from curves.formats.gltf import hermite_to_keys, keys_to_hermite, read_gltf
from curves.model import Curve, Key, Take
from tests.fuzzing import AT, CUT, JUNK, read_damaged
from tests.test_model import rich_take

ROBOT = "robotexpressive-threejs/RobotExpressive.glb"
VRMA = "three-vrm-test-vrma/test.vrma"


def naive_hermite(t, tk, v, a, b):
    """glTF 2.0 Appendix C, written out: the reference the Bezier form must equal."""
    i = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2)
    d = tk[i + 1] - tk[i]
    s = (t - tk[i]) / d
    return (
        (2 * s**3 - 3 * s**2 + 1) * v[i]
        + d * (s**3 - 2 * s**2 + s) * b[i]
        + (-2 * s**3 + 3 * s**2) * v[i + 1]
        + d * (s**3 - s**2) * a[i + 1]
    )


def test_hermite_bezier_conversion_is_exact():
    rng = np.random.default_rng(7)
    tk = np.cumsum(rng.uniform(0.05, 0.6, 12))
    v, a, b = rng.normal(size=(3, 12))
    fps = 30.0
    curve = Curve("x", hermite_to_keys(tk, v, a, b, fps))
    t = np.linspace(tk[0], tk[-1], 1001)[1:-1]
    np.testing.assert_allclose(curve.evaluate(t * fps), naive_hermite(t, tk, v, a, b), atol=1e-12)
    back = keys_to_hermite(curve.keys, fps)
    for x, y in zip(back, (tk, v, a, b), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-14)
    with pytest.raises(ToonfaceError, match="weighted"):
        keys_to_hermite([Key(0, 0, out_weight=0.5), Key(1, 1)], fps)


@pytest.mark.parametrize("ext", ["glb", "gltf"])
def test_round_trip_keeps_exact_keys(tmp_path, ext):
    take = rich_take()
    back = read_take(write_take(take, tmp_path / f"t.{ext}"))
    assert back.fps == take.fps and back.channels == take.channels and back.rig == take.rig
    for name in take.channels:
        assert back[name].keys == take[name].keys
    assert back.meta["emotion"] == "anger"


def _hermite_take():
    """Curves glTF holds natively: non-weighted Bezier, linear and TRS channels."""
    rng = np.random.default_rng(3)
    keys = [
        Key(float(f), float(v), "bezier", float(s), float(s), tangent_type="free")
        for f, v, s in zip([0, 4, 9, 12, 20], rng.normal(size=5), rng.normal(size=5) * 0.1, strict=True)
    ]
    lin = [Key(float(f), float(v), "linear") for f, v in zip([0, 5, 10, 15], rng.normal(size=4), strict=True)]
    curves = [Curve("jawOpen", keys), Curve("Head.translation.y", lin)]
    return Take.from_curves(curves, fps=30.0)  # fmt: skip


def test_plain_gltf_round_trip_without_extras(tmp_path):
    take = _hermite_take()
    p = write_take(take, tmp_path / "h.glb")
    back = read_gltf(p, use_extras=False)
    c, b = take["jawOpen"], back["jawOpen"]
    np.testing.assert_allclose(b.times, c.times, atol=1e-5)
    np.testing.assert_allclose(b.values, c.values, atol=1e-6)  # float32 storage
    np.testing.assert_allclose([k.out_slope for k in b], [k.out_slope for k in c], atol=1e-6)
    lin = back["Head.translation.y"]
    assert [k.interpolation for k in lin][:-1] == ["linear"] * 3
    assert {"Head.translation.x", "Head.translation.z"} <= set(back.channels)  # rest pose held
    t = np.linspace(0, 20, 401)
    np.testing.assert_allclose(lin.evaluate(t), take["Head.translation.y"].evaluate(t), atol=1e-6)


@pytest.mark.parametrize("tolerance", [None, 1e-6])
def test_weighted_and_step_segments_are_baked_closely(tmp_path, tolerance):
    take = rich_take()
    kw = {} if tolerance is None else {"tolerance": tolerance}
    back = read_gltf(write_take(take, tmp_path / "r.glb", **kw), use_extras=False)
    tol = BAKE_TOL if tolerance is None else tolerance
    t = np.linspace(0, 33, 3301)
    near_step = np.abs(t - 25.0) < 0.02  # the 0.01-frame ramp standing in for the step
    for name in take.channels:
        err = np.abs(back[name].evaluate(t) - take[name].evaluate(t))
        step_at = 25.0 if name == "jawOpen" else 27.0
        scale = max(1.0, float(np.ptp(take[name].values)))
        # within the tolerance (checked at eighths of each piece, so 1.5x between them), plus float32
        assert err[np.abs(t - step_at) >= 0.02].max() < 1.5 * tol * scale + 2e-6, name
    assert near_step.any()
    if tolerance is not None:  # the tight bake of before: more keys, 2e-5 everywhere
        loose = read_gltf(write_take(take, tmp_path / "l.glb"), use_extras=False)
        assert loose.meta["gltf"]["stored_keys"] < back.meta["gltf"]["stored_keys"]


def test_edited_file_falls_back_to_its_own_samples(tmp_path):
    p = write_take(_hermite_take(), tmp_path / "e.gltf")
    doc = json.loads(p.read_text())
    doc["animations"][0]["extras"]["toonface"]["curves"]["jawOpen"][1]["value"] += 1.0
    p.write_text(json.dumps(doc))
    back = read_take(p)
    assert back.meta["gltf"]["restored_from_extras"] == ["Head.translation.y"]
    assert back["jawOpen"].keys[1].tangent_type == "free"


def test_robot_expressive_morph_targets_and_nodes(external):
    path = external / ROBOT
    g = pygltflib.GLTF2().load(str(path))
    tk = read_take(path)
    assert tk.meta["animations"][:3] == ["Dance", "Death", "Idle"] and tk.fps == 24.0
    assert tk.channels[:3] == ["Angry", "Surprised", "Sad"]
    # the first weights sampler, decoded here independently of the reader
    anim = g.animations[0]
    ch = next(c for c in anim.channels if c.target.path == "weights")
    smp = anim.samplers[ch.sampler]
    blob = g.binary_blob()

    def floats(i):
        acc = g.accessors[i]
        view = g.bufferViews[acc.bufferView]
        off = (view.byteOffset or 0) + (acc.byteOffset or 0)
        n = acc.count * {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
        return np.array(struct.unpack_from(f"<{n}f", blob, off))

    times, vals = floats(smp.input), floats(smp.output).reshape(-1, 3)
    np.testing.assert_allclose(tk["Sad"].times, times * 24, atol=1e-4)
    np.testing.assert_allclose(tk["Sad"].values, vals[:, 2])
    yes = read_take(path, animation="Yes")
    assert yes.meta["animation"] == "Yes" and yes.channels[:3] == ["Angry", "Surprised", "Sad"]


def test_vrma_loads(external):
    tk = read_take(external / VRMA)
    assert len(tk.channels) == 9 and "happy" in tk.channels and "hips.translation.y" not in tk.channels
    # the expression peaks at 1.5 s (frame 36 at 24 fps) and is 0 at every other key
    assert tk["happy"].evaluate(36.0) == pytest.approx(1.0) and tk["happy"].values.sum() == pytest.approx(1.0)
    q = np.array([tk[f"rightUpperArm.rotation.{c}"].values for c in "xyzw"])
    np.testing.assert_allclose(np.linalg.norm(q, axis=0), 1.0, atol=1e-5)


def _doc(tmp_path):
    p = write_take(_hermite_take(), tmp_path / "b.gltf")
    return p, json.loads(p.read_text())


@pytest.mark.parametrize(
    "edit, what",
    [
        (
            lambda d: d["accessors"][d["animations"][0]["samplers"][0]["output"]].update(count=99),
            "count mismatch",
        ),
        (
            lambda d: d["accessors"][d["animations"][0]["samplers"][0]["input"]].update(count=3),
            "count mismatch",
        ),
        (
            lambda d: d["animations"][0]["channels"][0].update(sampler=7),
            "channel 0 refers to missing sampler 7",
        ),
        (lambda d: d["animations"][0]["channels"][0]["target"].update(node=42), "missing node 42"),
        (lambda d: d["animations"][0]["samplers"][0].update(interpolation="SMOOTH"), "unknown interpolation"),
        (lambda d: d.update(animations=[]), "has no animations"),
        (lambda d: d["buffers"][0].update(uri="data:application/octet-stream;base64,AAAA"), "truncated"),
    ],
)
def test_bad_gltf_names_what_is_wrong(tmp_path, edit, what):
    p, doc = _doc(tmp_path)
    edit(doc)
    p.write_text(json.dumps(doc))
    with pytest.raises(ToonfaceError, match=r"b\.gltf") as e:
        read_take(p)
    assert what in str(e.value)


def test_non_monotonic_nan_truncated_and_unknown_animation(tmp_path):
    take = _hermite_take()
    p = write_take(take, tmp_path / "m.glb")
    g = pygltflib.GLTF2().load(str(p))
    blob = bytearray(g.binary_blob())
    acc = g.accessors[g.animations[0].samplers[0].input]
    off = g.bufferViews[acc.bufferView].byteOffset or 0
    bad = bytearray(blob)
    struct.pack_into("<f", bad, off + 4, -1.0)
    g.set_binary_blob(bytes(bad))
    g.save_binary(str(tmp_path / "n.glb"))
    with pytest.raises(ToonfaceError, match=r"key 1 time .* does not come after"):
        read_take(tmp_path / "n.glb")
    struct.pack_into("<f", bad, off + 4, float("nan"))
    g.set_binary_blob(bytes(bad))
    g.save_binary(str(tmp_path / "n.glb"))
    with pytest.raises(ToonfaceError, match="not finite"):
        read_take(tmp_path / "n.glb")
    data = p.read_bytes()
    for cut in (10, len(data) // 2, len(data) - 8):
        (tmp_path / "c.glb").write_bytes(data[:cut])
        with pytest.raises(ToonfaceError, match=r"c\.glb"):
            read_take(tmp_path / "c.glb")
    with pytest.raises(ToonfaceError, match="no animation 'Dance'"):
        read_take(p, animation="Dance")


def test_baked_linear_export(tmp_path):
    take = rich_take()
    p = write_take(take, tmp_path / "baked.glb", bake_fps=48.0)
    plain = read_gltf(p, use_extras=False)
    assert {k.interpolation for c in plain.curves.values() for k in c.keys[:-1]} == {"linear"}
    t = np.arange(0.0, 33.0, 0.5)  # the bake grid (48 fps samples of a 24 fps take)
    for name in take.channels:
        np.testing.assert_allclose(plain[name].evaluate(t), take[name].evaluate(t), atol=1e-6)
    assert read_take(p)[take.channels[0]].keys == take[take.channels[0]].keys  # extras still exact


def fuzz_source(tmp_path):
    return write_take(_hermite_take(), tmp_path / "src.glb").read_bytes()


FUZZ_SUFFIX = ".glb"


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=CUT, junk=JUNK, at=AT)
def test_fuzzed_file_raises_only_toonface_error(tmp_path, cut, junk, at):
    read_damaged(fuzz_source(tmp_path), FUZZ_SUFFIX, tmp_path, cut, junk, at)


@pytest.mark.parametrize("field,value", [("byteLength", None), ("byteOffset", -4), ("byteStride", -8)])
def test_buffer_view_with_a_bad_field_is_named(tmp_path, field, value):
    import json

    p = write_take(_hermite_take(), tmp_path / "t.gltf")
    doc = json.loads(p.read_text())
    doc["bufferViews"][0][field] = value
    bad = tmp_path / "bad.gltf"
    bad.write_text(json.dumps(doc))
    with pytest.raises(ToonfaceError, match=f"bufferView 0 has a bad {field}"):
        read_take(bad, use_extras=False)
