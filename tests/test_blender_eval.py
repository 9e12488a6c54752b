"""Curve.evaluate against Blender's own F-curve evaluation (bpy, in a child process).

Blender builds F-curves with free, aligned, vector, auto and auto-clamped
handles and bezier/linear/constant segments, recalculates the handles the
types ask for, and evaluates them with ``fcurve.evaluate``.  The handles it
ends up with become toonface keys (slope and weight); toonface's exact
evaluation must agree to 1e-6.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

from curves.model import Curve, Key

pytestmark = pytest.mark.blender

SCRIPT = r"""
import json, sys
import bpy
from bpy_extras import anim_utils

bpy.ops.wm.read_factory_settings(use_empty=True)
spec = json.loads(sys.stdin.read())
ob = bpy.data.objects.new("probe", None)
bpy.context.scene.collection.objects.link(ob)
act = bpy.data.actions.new("probe")
ob.animation_data_create()
ob.animation_data.action = act
slot = act.slots.new(id_type="OBJECT", name="probe")
ob.animation_data.action_slot = slot
bag = anim_utils.action_ensure_channelbag_for_slot(act, slot)
out = []
for ci, curve in enumerate(spec["curves"]):
    fc = bag.fcurves.new(f'["c{ci}"]', index=0)
    fc.keyframe_points.add(len(curve))
    for kp, k in zip(fc.keyframe_points, curve):
        kp.co = (k["t"], k["v"])
        kp.interpolation = k["interp"]
        kp.handle_left_type = k["left_type"]
        kp.handle_right_type = k["right_type"]
        if "left" in k:
            kp.handle_left = k["left"]
        if "right" in k:
            kp.handle_right = k["right"]
    fc.update()  # sorts keys and recalculates handles as their types ask
    keys = [{"co": list(kp.co), "left": list(kp.handle_left), "right": list(kp.handle_right),
             "interp": kp.interpolation, "types": [kp.handle_left_type, kp.handle_right_type]}
            for kp in fc.keyframe_points]
    out.append({"keys": keys, "values": [fc.evaluate(f) for f in spec["frames"]]})
print("RESULT" + json.dumps(out))
"""

INTERP = {"BEZIER": "bezier", "LINEAR": "linear", "CONSTANT": "constant"}


def spec_curves():
    def k(t, v, lt="AUTO_CLAMPED", rt=None, interp="BEZIER", left=None, right=None):
        d = {"t": t, "v": v, "interp": interp, "left_type": lt, "right_type": rt or lt}
        if left is not None:
            d["left"] = left
        if right is not None:
            d["right"] = right
        return d

    return [
        [k(0, 0.0), k(6, 0.9), k(11, 0.2), k(15, 0.25), k(24, -0.4), k(30, 0.1)],
        [
            k(0, 0.0, "FREE", right=(4.0, 1.5)),
            k(5, 0.5, "FREE", left=(1.0, 0.9), right=(9.5, -0.6)),  # handles reaching past the neighbour
            k(9, 0.1, "ALIGNED", left=(7.0, 0.4), right=(10.0, -0.1)),
            k(13, 0.7, "VECTOR"),
            k(18, 0.3, "AUTO"),
            k(22, 0.35, "FREE", left=(21.9, 0.9), right=(22.2, 0.35)),  # short, steep
            k(30, 0.0, "AUTO_CLAMPED"),
        ],
        [
            k(0, 0.2, interp="LINEAR"),
            k(4, 0.8, interp="CONSTANT"),
            k(9, -0.3),
            k(14, 0.6, "VECTOR", interp="LINEAR"),
            k(20, 0.1),
            k(26, 0.4, "FREE", left=(24.0, 0.0), right=(27.0, 0.8)),
        ],
    ]


def keys_from_blender(bkeys):
    """Blender's absolute handles as toonface slope/weight keys (the model's handle convention)."""
    t = [b["co"][0] for b in bkeys]
    n = len(t)
    out = []
    for i, b in enumerate(bkeys):
        ti, vi = b["co"]
        d_prev = t[i] - t[i - 1] if i > 0 else t[1] - t[0]
        d_next = t[i + 1] - t[i] if i < n - 1 else t[-1] - t[-2]
        lx, ly = b["left"]
        rx, ry = b["right"]
        s_in = (vi - ly) / (ti - lx) if ti != lx else 0.0
        s_out = (ry - vi) / (rx - ti) if rx != ti else 0.0
        out.append(Key(ti, vi, INTERP[b["interp"]], s_in, s_out, (ti - lx) / d_prev, (rx - ti) / d_next,
                       b["types"][1].lower()))  # fmt: skip
    return out


@pytest.fixture(scope="module")
def blender_result():
    if importlib.util.find_spec("bpy") is None:
        pytest.skip("bpy is not installed")
    frames = np.concatenate([np.linspace(-2.0, 32.0, 341), [5.0, 9.0, 13.0, 22.0, 22.05]])
    spec = {"curves": spec_curves(), "frames": frames.tolist()}
    r = subprocess.run([sys.executable, "-c", SCRIPT], input=json.dumps(spec), capture_output=True,
                       text=True, timeout=240)  # fmt: skip
    line = next((ln for ln in r.stdout.splitlines() if ln.startswith("RESULT")), None)
    assert line is not None, r.stderr[-2000:]
    return frames, json.loads(line[len("RESULT") :])


@pytest.mark.parametrize("which", [0, 1, 2])
def test_evaluate_matches_blender(blender_result, which):
    frames, result = blender_result
    res = result[which]
    curve = Curve(f"c{which}", keys_from_blender(res["keys"]))
    np.testing.assert_allclose(curve.evaluate(frames), res["values"], atol=1e-6, rtol=0)


def test_blender_kept_the_handle_types_we_asked_for(blender_result):
    _, result = blender_result
    types = {t for r in result for k in r["keys"] for t in k["types"]}
    assert {"FREE", "ALIGNED", "VECTOR", "AUTO", "AUTO_CLAMPED"} <= types
    # the overlong free handles really do overlap in time, so Blender's correction is exercised
    k = result[1]["keys"]
    assert (k[0]["right"][0] - k[0]["co"][0]) + (k[1]["co"][0] - k[1]["left"][0]) > k[1]["co"][0] - k[0][
        "co"
    ][0]
