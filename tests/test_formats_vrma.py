"""VRM Animation (.vrma) writing: the shared test.vrma round trip, expressions, what VRM cannot hold."""

from __future__ import annotations

import struct

import numpy as np
import pygltflib
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.errors import ToonfaceError
from curves.formats import WRITE_EXTENSIONS, read_take, write_take
from curves.formats.gltf import read_gltf
from curves.model import Curve, Key, Take
from protocol.cli import main as toonface

VRMA = "three-vrm-test-vrma/test.vrma"
LIVELINK = "livelinkface-jmtechart/MySlate_3_Jason_Millers_iPhone.csv"


def by_name(path):
    """The file's extension with node indices replaced by node names, decoded with pygltflib alone."""
    g = pygltflib.GLTF2().load_binary(str(path))
    ext = g.extensions["VRMC_vrm_animation"]
    names = [n.name for n in g.nodes]
    out = {"spec": ext["specVersion"], "used": g.extensionsUsed}
    out["bones"] = {b: names[s["node"]] for b, s in ext.get("humanoid", {}).get("humanBones", {}).items()}
    out["expressions"] = {
        grp: {e: names[s["node"]] for e, s in t.items()} for grp, t in ext.get("expressions", {}).items()
    }
    out["lookAt"] = names[ext["lookAt"]["node"]] if "lookAt" in ext else None
    out["rest"] = {
        n.name: (n.translation, n.rotation, n.scale, sorted(names[c] for c in n.children)) for n in g.nodes
    }
    return g, out  # fmt: skip


def samples(g, node_name, path):
    """(times, output rows) of the sampler animating ``node_name``'s ``path``, from the binary chunk."""
    blob = g.binary_blob()
    node = next(i for i, n in enumerate(g.nodes) if n.name == node_name)
    anim = g.animations[0]
    ch = next(c for c in anim.channels if c.target.node == node and c.target.path == path)
    smp = anim.samplers[ch.sampler]

    def floats(i):
        acc = g.accessors[i]
        off = (g.bufferViews[acc.bufferView].byteOffset or 0) + (acc.byteOffset or 0)
        n = acc.count * {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
        return np.array(struct.unpack_from(f"<{n}f", blob, off))

    return smp.interpolation, floats(smp.input), floats(smp.output)


def test_vrma_is_writable():
    assert ".vrma" in WRITE_EXTENSIONS


def test_vrma_round_trip_of_the_shared_file(tmp_path, external):
    src = external / VRMA
    take = read_take(src)
    out = write_take(take, tmp_path / "again.vrma")
    g0, want = by_name(src)
    g1, got = by_name(out)
    assert got == want  # same skeleton, rest pose, hierarchy, bone, expression and lookAt maps
    for node, path in (("rightUpperArm", "rotation"), ("happy", "translation"), ("lookAt", "rotation")):
        i0, t0, v0 = samples(g0, node, path)
        i1, t1, v1 = samples(g1, node, path)
        assert i1 == i0 == "LINEAR"
        np.testing.assert_array_equal(t1, t0)
        np.testing.assert_allclose(v1, v0, atol=1e-7)
    back = read_take(out)
    assert back.channels == take.channels and back.fps == take.fps
    for name in take.channels:
        assert back[name].keys == take[name].keys
    plain = read_gltf(out, use_extras=False)
    assert plain["happy"].evaluate(36.0) == pytest.approx(1.0) and plain.meta["vrma"] == take.meta["vrma"]
    assert write_take(back, tmp_path / "third.vrma").read_bytes() == out.read_bytes()  # deterministic


def test_expressions_from_a_stylized_take(tmp_path):
    keys = [Key(0, 0.0, "bezier", 0.0, 0.05, 1 / 3, 0.2), Key(6, 1.0, "bezier", 0.0, 0.0, 0.5),
            Key(14, 0.0, "linear"), Key(20, 0.3, "constant"), Key(26, 0.0)]  # fmt: skip
    blink = Curve("blinkLeft", keys)
    jaw = Curve("jawOpen", [Key(0, 0.1, "linear"), Key(10, 0.6, "linear"), Key(30, 0.2)])
    take = Take.from_curves([blink, jaw], fps=30.0)
    out = write_take(take, tmp_path / "face.vrma")
    g, ext = by_name(out)
    assert ext["expressions"] == {"preset": {"blinkLeft": "blinkLeft"}, "custom": {"jawOpen": "jawOpen"}}
    assert ext["bones"] == {} and ext["lookAt"] is None
    interp, t, v = samples(g, "jawOpen", "translation")
    assert interp == "LINEAR" and list(t * 30) == pytest.approx([0, 10, 30])  # linear keys stay keys
    interp, t, v = samples(g, "blinkLeft", "translation")
    frames = t * 30
    assert interp == "LINEAR" and set(range(0, 15)) <= set(np.round(frames, 4))  # Bezier: every frame
    np.testing.assert_allclose(v.reshape(-1, 3)[:, 1:], 0.0)  # the weight is x alone
    tt = np.linspace(0, 30, 901)
    player = np.interp(tt, frames, v.reshape(-1, 3)[:, 0])  # what a VRM player plays: linear
    step = (tt > 25.98) & (tt <= 26.0)  # the 0.01-frame ramp standing in for the step at frame 26
    err = np.abs(player - blink.evaluate(tt))
    whole = np.isclose(tt, np.round(tt))
    assert err[whole & ~step].max() < 1e-6  # exact at every frame
    assert err[~step].max() < 0.03  # between frames, linear playback of a 6-frame blink
    assert err[(tt >= 14) & ~step].max() < 1e-6  # linear and constant keys: exact everywhere
    back = read_take(out)
    assert back["blinkLeft"].keys == blink.keys and back["jawOpen"].keys == jaw.keys


def test_unwritable_channels_are_named(tmp_path, external, capsys):
    take = Take.from_curves(
        [
            Curve("headYaw", [Key(0, -0.108), Key(10, 0.013)]),
            Curve("lookUp", [Key(0, 0.0), Key(10, 1.0)]),
            Curve("Head.translation.y", [Key(0, 0.0), Key(10, 1.0)]),
            Curve("jawOpen", [Key(0, 0.0), Key(10, 1.0)]),
            Curve("mouthLeft", [Key(0, -0.2), Key(10, 1.0)]),
        ]
    )
    with pytest.raises(ToonfaceError, match=r"bad\.vrma: VRM animation cannot hold 4 channels") as e:
        write_take(take, tmp_path / "bad.vrma")
    for what in (
        "headYaw (rotations in radians",
        "lookUp (gaze presets",
        "Head.translation.y (nodes the take's VRM skeleton does not have)",
        "mouthLeft [-0.2, 1] (expression weights must lie in [0, 1])",
    ):
        assert what in str(e.value)
    mocap = tmp_path / "m.csv"
    mocap.write_bytes((external / LIVELINK).read_bytes())
    assert toonface(["curves", "convert", str(mocap), str(tmp_path / "m.vrma")]) == 2
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1
        and "9 channels: headYaw, headPitch, headRoll, leftEyeYaw, leftEyePitch and 4 more (rotations" in err
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]  # nothing written, nothing left behind
    vrma = read_take(external / VRMA)
    vrma.curves["hips.scale.x"] = Curve("hips.scale.x", [Key(0, 1.0), Key(5, 2.0)])
    vrma.curves["spine.translation.y"] = Curve("spine.translation.y", [Key(0, 0.0), Key(5, 0.1)])
    with pytest.raises(ToonfaceError) as e:
        write_take(vrma, tmp_path / "b.vrma")
    assert "hips.scale.x (VRM animation scales no bone)" in str(e.value)
    assert "spine.translation.y (VRM animation moves only hips)" in str(e.value)
    assert not (tmp_path / "b.vrma").exists()


def test_a_damaged_skeleton_is_named(tmp_path, external):
    take = read_take(external / VRMA)
    take.meta["vrma"]["nodes"][0]["rotation"] = [0.0, 1.0]
    with pytest.raises(ToonfaceError, match=r"d\.vrma: the take's VRM skeleton .* is damaged"):
        write_take(take, tmp_path / "d.vrma")
    assert not (tmp_path / "d.vrma").exists()


JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-3, 60)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=6),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(where=st.sampled_from(["", "humanoid", "expressions", "lookAt", "children"]), value=JSON)
def test_a_damaged_extension_raises_only_toonface_error(tmp_path, external, where, value):
    """The reader and then the writer meet whatever a file's extension or hierarchy holds (JSON values)."""
    g = pygltflib.GLTF2().load_binary(str(external / VRMA))
    if where == "":
        g.extensions["VRMC_vrm_animation"] = value
    elif where == "children":
        g.nodes[0].children = value
    else:
        g.extensions["VRMC_vrm_animation"][where] = value
    p = tmp_path / "fuzz.vrma"
    g.save_binary(str(p))
    try:
        write_take(read_take(p), tmp_path / "out.vrma")
    except ToonfaceError:
        pass
