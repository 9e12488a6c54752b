"""Writing VRM Animation (``.vrma``): glTF binary with the ``VRMC_vrm_animation`` extension.

What a channel becomes (the extension is described in :mod:`curves.formats._vrma`):

* a channel not named like a node's TRS (``happy``, ``eyeBlinkLeft``) is an
  expression: a node of its own, named by it, whose x translation is the
  weight; VRM's preset names (``happy``, ``aa``, ``blinkLeft``, ...) go under
  ``expressions.preset``, every other name under ``expressions.custom``;
* ``<node>.rotation|translation|scale.<c>`` animates that node of the take's
  VRM skeleton, which a take read from a ``.vrma`` carries in
  ``take.meta["vrma"]`` (the humanoid bones' rest pose, parents, the bone and
  lookAt maps); the file gets the same skeleton and maps back.

Refused, with one error naming the file and the channels: a weight a VRM
player would clamp (values outside [0, 1] by more than ``WEIGHT_SLACK``), the
Live Link head and eye rotations (radians: VRM animation rotates a head only
as a humanoid bone, and toonface does not make up a humanoid skeleton and
its T-pose), the ``look*`` presets (VRM leaves gaze to ``lookAt``), a TRS channel of a
node the skeleton lacks, a translated bone other than ``hips`` and a scaled
bone (the extension's rules).

Players interpolate VRM animation linearly (three-vrm copies the samples of
an expression track and plays them linearly), so every sampler is LINEAR or
STEP: linear and constant keys exactly, Bezier segments sampled at every frame
of the take and at its keys (the VRM specification suggests about 30 samples
a second), rotations normalized to unit quaternions where they are not.
The exact keys go in ``animation.extras`` as for glTF, so toonface reads
them back unchanged
(``tests/test_formats_vrma.py``, ``test_vrma_round_trip_of_the_shared_file``,
``test_expressions_from_a_stylized_take``, ``test_unwritable_channels_are_named``).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np

from common.errors import ToonfaceError
from curves.arkit import LIVELINK_ROTATIONS
from curves.formats._gltf_spline import MERGE, STEP_RAMP, sampler_kind, union_times
from curves.formats._vrma import EXTENSION, LOOKAT_PRESETS, PRESETS
from curves.formats.gltf import TRS_COMPONENTS
from curves.formats.gltf_write import TRS_NAME, GltfBuilder, rest_value
from curves.model import Curve, Key, Take

__all__ = ["write_vrma"]

WEIGHT_SLACK = 0.05  # an expression weight may overshoot [0, 1] by this much (a player clamps it)


def _linear_frames(c: Curve) -> np.ndarray:
    """Frames at which a linear interpolation of the curve's values is the curve: its keys, every
    frame inside a Bezier segment, and the end of a step's hold (a ramp of ``STEP_RAMP`` frames)."""
    keys = c.keys
    frames: list[float] = [k.time for k in keys]
    for k0, k1 in itertools.pairwise(keys):
        if k0.interpolation == "bezier":
            frames.extend(np.arange(math.floor(k0.time) + 1, k1.time - MERGE).tolist())
        elif k0.interpolation == "constant":
            frames.append(k1.time - min(STEP_RAMP, (k1.time - k0.time) / 10.0))
    return np.array(frames)


def _sampler(curves: list[Curve], rotation: bool = False) -> tuple[str, np.ndarray, np.ndarray]:
    """(interpolation, frames, values (n, m)) of curves sharing one LINEAR or STEP sampler.

    The values are the curves' own at every sample time; a rotation's are
    normalized where they are not unit quaternions to 1e-3 (glTF wants them unit).
    """
    step = all(sampler_kind(c) == "STEP" for c in curves)
    t = union_times([c.times if step else _linear_frames(c) for c in curves])
    values = np.column_stack([c.evaluate(t) for c in curves])
    if rotation:  # unit quaternions, as glTF wants; the take's own near-unit keys are left as they are
        norm = np.linalg.norm(values, axis=1, keepdims=True)
        values = np.where(
            (np.abs(norm - 1.0) > 1e-3) & (norm > 0), values / np.where(norm > 0, norm, 1.0), values
        )
    return ("STEP" if step else "LINEAR"), t, values


def _check(
    take: Take, skel: dict[str, Any], path: Path
) -> tuple[dict[str, Curve], dict[tuple[str, str], dict]]:
    """The expressions and the TRS channels by (node, path); every channel VRM cannot hold, refused."""
    names = {n.get("name") for n in skel.get("nodes", []) if isinstance(n, dict)}
    bones = {v: k for k, v in skel.get("humanBones", {}).items()}
    exprs: dict[str, Curve] = {}
    trs: dict[tuple[str, str], dict[str, Curve]] = {}
    bad: dict[str, list[str]] = {}  # why -> the channels

    def refuse(why: str, what: str) -> None:
        bad.setdefault(why, []).append(what)

    for name, c in take.curves.items():
        if not c.keys:
            continue
        m = TRS_NAME.match(name)
        if m and m["c"] in TRS_COMPONENTS[m["path"]]:
            node, tpath, bone = m["node"], m["path"], bones.get(m["node"])
            if node not in names:
                refuse("nodes the take's VRM skeleton does not have", name)
            elif bone is not None and tpath == "scale":
                refuse("VRM animation scales no bone", name)
            elif bone is not None and tpath == "translation" and bone != "hips":
                refuse("VRM animation moves only hips", name)
            else:
                trs.setdefault((node, tpath), {})[m["c"]] = c
            continue
        lo, hi = float(c.values.min()), float(c.values.max())
        if name in LOOKAT_PRESETS:
            refuse("gaze presets, which VRM animation leaves to lookAt", name)
        elif name.rsplit(".", 1)[-1] in LIVELINK_ROTATIONS:
            refuse("rotations in radians; VRM rotates only humanoid bones", name)
        elif lo < -WEIGHT_SLACK or hi > 1 + WEIGHT_SLACK:
            refuse("expression weights must lie in [0, 1]", f"{name} [{lo:.3g}, {hi:.3g}]")
        else:
            exprs[name] = c
    if bad:
        n = sum(len(v) for v in bad.values())
        parts = [
            f"{', '.join(v[:5])}{f' and {len(v) - 5} more' if len(v) > 5 else ''} ({why})"
            for why, v in bad.items()
        ]
        raise ToonfaceError(
            f"VRM animation cannot hold {n} channel{'s' if n > 1 else ''}: {'; '.join(parts)} "
            "(write .glb or .gltf for these)",
            path=path,
        )
    return exprs, trs


def _node_ok(n: Any) -> bool:
    if not isinstance(n, dict) or not isinstance(n.get("name"), str):
        return False
    sizes = {"translation": 3, "rotation": 4, "scale": 3}
    return all(
        isinstance(n[f], list)
        and len(n[f]) == k
        and all(isinstance(x, (int, float)) and math.isfinite(x) for x in n[f])
        for f, k in sizes.items()
        if f in n
    )


def _skeleton(take: Take, path: Path) -> dict[str, Any]:
    """The take's VRM skeleton (``take.meta["vrma"]``, empty if it has none); a damaged one is an error."""
    skel = take.meta.get("vrma", {})
    ok = isinstance(skel, dict) and isinstance(skel.get("nodes", []), list)
    ok = (
        ok
        and all(_node_ok(n) for n in skel.get("nodes", []))
        and isinstance(skel.get("humanBones", {}), dict)
    )
    if not ok:
        raise ToonfaceError("the take's VRM skeleton (meta 'vrma') is damaged", path=path)
    return skel


def write_vrma(take: Take, path: str | Path, animation_name: str | None = None) -> Path:
    """Write ``take`` as a VRM animation (see the module docstring), atomically."""
    path = Path(path)
    skel = _skeleton(take, path)
    exprs, trs = _check(take, skel, path)
    if not exprs and not trs:
        raise ToonfaceError("take has no keyed channels to write", path=path)
    if take.start < 0:
        raise ToonfaceError(f"glTF times cannot be negative (first key at frame {take.start:g})", path=path)
    fps = float(take.fps)
    b = GltfBuilder(path, fps, animation_name or str(take.meta.get("animation", "toonface")))
    for n in skel.get("nodes", []):
        parent = b.nodes.get(n["parent"]) if isinstance(n.get("parent"), str) else None
        rest = {f: n[f] for f in ("translation", "rotation", "scale") if f in n}
        b.node(n["name"], parent=parent, **rest)
    ext: dict[str, Any] = {"specVersion": "1.0"}
    bones = {
        bone: {"node": b.nodes[node]} for bone, node in skel.get("humanBones", {}).items() if node in b.nodes
    }
    if bones:
        ext["humanoid"] = {"humanBones": bones}
    look = skel.get("lookAt")
    if isinstance(look, dict) and look.get("node") in b.nodes:
        ext["lookAt"] = {"node": b.nodes[look["node"]]}
        if isinstance(look.get("offsetFromHeadBone"), list):
            ext["lookAt"]["offsetFromHeadBone"] = look["offsetFromHeadBone"]
    for (node, tpath), comps in trs.items():
        start = min(c.start for c in comps.values())
        rest = next((n.get(tpath) for n in skel["nodes"] if n["name"] == node), None)
        curves = [
            comps.get(ax) or Curve(f"{node}.{tpath}.{ax}", [_hold(start, rest, tpath, j, ax)])
            for j, ax in enumerate(TRS_COMPONENTS[tpath])
        ]
        interp, t, values = _sampler(curves, rotation=tpath == "rotation")
        b.sampler(interp, t / fps, values, b.nodes[node], tpath, curves[0].name)
    table: dict[str, dict[str, Any]] = {}
    for name, c in exprs.items():
        node_name = name
        while node_name in b.nodes:
            node_name += "_"
        interp, t, values = _sampler([c])
        rows = np.column_stack([values[:, 0], np.zeros(t.size), np.zeros(t.size)])
        b.sampler(interp, t / fps, rows, b.node(node_name), "translation", name)
        table.setdefault("preset" if name in PRESETS else "custom", {})[name] = {"node": b.nodes[node_name]}
    if table:
        ext["expressions"] = table
    b.gltf.extensions = {EXTENSION: ext}
    b.gltf.extensionsUsed = [EXTENSION]
    b.keep_exact(take, 0.0)
    return b.save()


def _hold(start: float, rest: Any, tpath: str, j: int, ax: str) -> Key:
    """A key holding an unanimated component at its rest value (the node's own, else glTF's default)."""
    value = float(rest[j]) if isinstance(rest, list) and len(rest) > j else rest_value(tpath, ax)
    return Key(start, value, "linear")
