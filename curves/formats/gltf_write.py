"""Writing glTF 2.0 animation (``.gltf`` with an embedded buffer, or ``.glb``).

The channel names, the Hermite <-> Bezier conversion and what is
approximated are described in :mod:`curves.formats.gltf`.  A written take
reads back with its exact keys, and read without the extras follows the curve
to float32 precision, within 2e-5 where weighted or step segments are baked
(``tests/test_formats_gltf.py``, ``test_round_trip_keeps_exact_keys``,
``test_plain_gltf_round_trip_without_extras``,
``test_weighted_and_step_segments_are_baked_closely``, ``test_baked_linear_export``).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib
from numpy.typing import NDArray

from common.atomic import atomic_path
from common.errors import ToonfaceError
from curves.formats._gltf_buffers import BufferBuilder
from curves.formats.gltf import TRS_COMPONENTS
from curves.model import NONWEIGHTED, Curve, Key, Take

__all__ = ["write_gltf"]

TRS_NAME = re.compile(r"^(?P<node>.+)\.(?P<path>translation|rotation|scale)\.(?P<c>[xyzw])$")
STEP_RAMP = 0.01  # frames: the ramp that stands in for a step inside a cubic curve
MERGE = 1e-4  # frames: key times closer than this share one glTF key
BAKE_TOL = 1e-6  # weighted segments are baked to this error (times the curve's value range)

Knot = tuple[float, float, float, float]  # time (frames), value, in slope, out slope (per frame)


def _rest_value(path: str, comp: str) -> float:
    return 1.0 if path == "scale" or (path == "rotation" and comp == "w") else 0.0


def _is_hermite(k0: Key, k1: Key) -> bool:
    return abs(k0.out_weight - NONWEIGHTED) < 1e-9 and abs(k1.in_weight - NONWEIGHTED) < 1e-9


def hermite_knots(curve: Curve) -> list[Knot]:
    """The curve as a cubic Hermite spline in frames (exact where glTF can be)."""
    keys = curve.keys
    knots: list[list[float]] = [[k.time, k.value, k.in_slope, k.out_slope] for k in keys[:1]]
    for i in range(len(keys) - 1):
        k0, k1 = keys[i], keys[i + 1]
        d = k1.time - k0.time
        nxt = [k1.time, k1.value, k1.in_slope, k1.out_slope]
        if k0.interpolation == "linear":
            sec = (k1.value - k0.value) / d
            knots[-1][3] = sec
            nxt[2] = sec
        elif k0.interpolation == "constant":
            e = min(STEP_RAMP, d / 10.0)
            knots[-1][3] = 0.0
            ramp = (k1.value - k0.value) / e
            knots.append([k1.time - e, k0.value, 0.0, ramp])
            nxt[2] = ramp
        elif not _is_hermite(k0, k1):
            for t in _bake_points(curve, k0.time, k1.time, k0.out_slope, k1.in_slope):
                v, sl = float(curve.evaluate(t)), float(curve.slope(t))
                knots.append([t, v, sl, sl])
        knots.append(nxt)
    return [tuple(k) for k in knots]  # type: ignore[misc]


def _hermite_value(t0: Any, v0: Any, b0: Any, t1: Any, v1: Any, a1: Any, t: Any) -> Any:
    """Cubic Hermite through (t0, v0) and (t1, v1) with slopes b0 and a1 (glTF Appendix C)."""
    d = t1 - t0
    s = (t - t0) / d
    return (
        (2 * s**3 - 3 * s**2 + 1) * v0
        + (s**3 - 2 * s**2 + s) * d * b0
        + (-2 * s**3 + 3 * s**2) * v1
        + (s**3 - s**2) * d * a1
    )


def _bake_points(curve: Curve, t0: float, t1: float, s0: float, s1: float) -> list[float]:
    """Interior times at which Hermite pieces follow a weighted Bezier segment to ``BAKE_TOL``.

    Pieces are halved, level by level (each level one vectorized evaluation),
    until the Hermite piece through the exact values and slopes at its ends
    matches the curve at a quarter, half and three quarters of the piece.
    """
    scale = max(1.0, float(np.ptp(curve.values)))
    v0, v1 = (float(x) for x in curve.evaluate(np.array([t0, t1])))
    pending = [(t0, v0, s0, t1, v1, s1)]
    cuts: list[float] = []
    for _ in range(12):
        if not pending:
            break
        p = np.array(pending)
        probe = p[:, [0]] + (p[:, [3]] - p[:, [0]]) * np.array([0.25, 0.5, 0.75])
        herm = _hermite_value(p[:, [0]], p[:, [1]], p[:, [2]], p[:, [3]], p[:, [4]], p[:, [5]], probe)
        err = np.abs(herm - curve.evaluate(probe)).max(axis=1)
        split = p[err > BAKE_TOL * scale]
        if split.size == 0:
            break
        tm = 0.5 * (split[:, 0] + split[:, 3])
        vm, sm = curve.evaluate(tm), curve.slope(tm)
        cuts.extend(tm.tolist())
        pending = [
            piece
            for (a, va, sa, b, vb, sb), m, v, sl in zip(split, tm, vm, sm, strict=True)
            for piece in ((a, va, sa, m, v, sl), (m, v, sl, b, vb, sb))
        ]
    return sorted(cuts)


def _hermite_at(knots: list[Knot], times: NDArray[np.float64]) -> NDArray[np.float64]:
    """(value, in slope, out slope) of a Hermite spline at ``times``, shape (n, 3)."""
    kt = np.array([k[0] for k in knots])
    out = np.empty((times.size, 3))
    for j, t in enumerate(times):
        i = int(np.searchsorted(kt, t))
        if i < len(kt) and abs(kt[i] - t) < MERGE:
            _, v, a, b = knots[i]
            out[j] = (v, a if i > 0 or t >= kt[0] else 0.0, b)
        elif i > 0 and abs(kt[i - 1] - t) < MERGE:
            _, v, a, b = knots[i - 1]
            out[j] = (v, a, b)
        elif i == 0:
            out[j] = (knots[0][1], 0.0, 0.0)
        elif i == len(kt):
            out[j] = (knots[-1][1], 0.0, 0.0)
        else:
            (t0, v0, _, b0), (t1, v1, a1, _) = knots[i - 1], knots[i]
            d = t1 - t0
            s = (t - t0) / d
            val = _hermite_value(t0, v0, b0, t1, v1, a1, t)
            der = (
                (6 * s**2 - 6 * s) * v0
                + (3 * s**2 - 4 * s + 1) * d * b0
                + (-6 * s**2 + 6 * s) * v1
                + (3 * s**2 - 2 * s) * d * a1
            ) / d
            out[j] = (val, der, der)
    return out


def _union(times: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    allt = np.unique(np.concatenate(times))
    keep = [allt[0]]
    for t in allt[1:]:
        if t - keep[-1] >= MERGE:
            keep.append(t)
    return np.array(keep)


def _first_last(knots: list[Knot], union: NDArray[np.float64]) -> list[Knot]:
    """Hold the end values flat where the shared key times reach beyond this curve."""
    ks = list(knots)
    if union[0] < ks[0][0] - MERGE:
        t, v, _, b = ks[0]
        ks[0] = (t, v, 0.0, b)
    if union[-1] > ks[-1][0] + MERGE:
        t, v, a, _ = ks[-1]
        ks[-1] = (t, v, a, 0.0)
    return ks


def sampler_data(curves: list[Curve], fps: float) -> tuple[str, NDArray[np.float64], NDArray[np.float64]]:
    """(interpolation, times in seconds, output rows) of curves sharing one sampler.

    Output rows are ``(n, m)`` for LINEAR/STEP and ``(3n, m)`` (in-tangent,
    value, out-tangent per key, tangents per second) for CUBICSPLINE.
    """
    interps = {k.interpolation for c in curves for k in c.keys[:-1]}
    if interps <= {"linear"} or interps <= {"constant"}:
        union = _union([c.times for c in curves])
        values = np.column_stack([c.evaluate(union) for c in curves])
        return ("STEP" if interps == {"constant"} else "LINEAR"), union / fps, values
    knots = [hermite_knots(c) for c in curves]
    union = _union([np.array([k[0] for k in ks]) for ks in knots])
    cols = [_hermite_at(_first_last(ks, union), union) for ks in knots]
    n, m = union.size, len(curves)
    rows = np.empty((n, 3, m))
    for j, col in enumerate(cols):
        rows[:, 0, j] = col[:, 1] * fps
        rows[:, 1, j] = col[:, 0]
        rows[:, 2, j] = col[:, 2] * fps
    return "CUBICSPLINE", union / fps, rows.reshape(3 * n, m)


def _json_safe(obj: Any) -> Any:
    from curves.formats.canonical import _json_default

    try:
        return json.loads(json.dumps(obj, default=_json_default, allow_nan=False))
    except (TypeError, ValueError):
        return None


def write_gltf(
    take: Take, path: str | Path, animation_name: str | None = None, bake_fps: float | None = None
) -> Path:
    """Write ``take`` as one glTF animation (``.glb`` binary or ``.gltf`` with embedded data).

    Channels named ``<node>.translation|rotation|scale.<c>`` drive node TRS
    (missing components hold the rest pose); all others are morph-target
    weights of a one-triangle mesh ``face``.  Exact keys are kept in
    ``animation.extras.toonface`` (see :mod:`curves.formats.gltf`).

    ``bake_fps`` samples every curve at that rate and writes LINEAR samplers,
    for importers that do not honour CUBICSPLINE tangents (Blender 5.0's
    importer gives the keys AUTO handles: observed with bpy 5.0.1).
    """
    from curves.formats.canonical import _key_dict

    path = Path(path)
    fps = float(take.fps)
    trs: dict[tuple[str, str], dict[str, Curve]] = {}
    morph: list[Curve] = []
    if bake_fps is not None and not (math.isfinite(bake_fps) and bake_fps > 0):
        raise ToonfaceError(f"bake_fps must be a positive number, got {bake_fps!r}", path=path)
    for name, c in take.curves.items():
        if not c.keys:
            continue
        if bake_fps is not None and len(c) > 1:
            frames, values = c.sample(bake_fps, fps)
            c = Curve.from_samples(name, values, start=float(frames[0]), step=fps / bake_fps)
        m = TRS_NAME.match(name)
        if m and m["c"] in TRS_COMPONENTS[m["path"]]:
            trs.setdefault((m["node"], m["path"]), {})[m["c"]] = c
        else:
            morph.append(c)
    if not trs and not morph:
        raise ToonfaceError("take has no keyed channels to write", path=path)
    if take.start < 0:
        raise ToonfaceError(f"glTF times cannot be negative (first key at frame {take.start:g})", path=path)

    gltf = pygltflib.GLTF2(asset=pygltflib.Asset(generator="toonface", version="2.0"))
    gltf.scenes = [pygltflib.Scene(nodes=[])]
    gltf.scene = 0
    bb = BufferBuilder(gltf)
    nodes: dict[str, int] = {}

    def node(name: str, mesh: int | None = None) -> int:
        if name not in nodes:
            gltf.nodes.append(pygltflib.Node(name=name, mesh=mesh))
            nodes[name] = len(gltf.nodes) - 1
            gltf.scenes[0].nodes.append(nodes[name])
        return nodes[name]

    anim = pygltflib.Animation(name=animation_name or str(take.meta.get("animation", "toonface")))

    def add_sampler(curves: list[Curve], target: int, tpath: str) -> None:
        interp, times, rows = sampler_data(curves, fps)
        t32 = times.astype(np.float32)
        if t32.size > 1 and np.any(np.diff(t32) <= 0):
            raise ToonfaceError(
                f"channel {curves[0].name!r}: keys too close together for glTF's float32 times", path=path
            )
        inp = bb.add(times.reshape(-1, 1), "SCALAR", minmax=True)
        if tpath == "weights":
            out = bb.add(rows.reshape(-1, 1), "SCALAR")
        else:
            out = bb.add(rows, "VEC4" if tpath == "rotation" else "VEC3")
        anim.samplers.append(pygltflib.AnimationSampler(input=inp, output=out, interpolation=interp))
        anim.channels.append(
            pygltflib.AnimationChannel(
                sampler=len(anim.samplers) - 1,
                target=pygltflib.AnimationChannelTarget(node=target, path=tpath),
            )
        )

    for (nname, tpath), comps in trs.items():
        start = min(c.start for c in comps.values())
        curves = [
            comps.get(c) or Curve(f"{nname}.{tpath}.{c}", [Key(start, _rest_value(tpath, c), "linear")])
            for c in TRS_COMPONENTS[tpath]
        ]
        add_sampler(curves, node(nname), tpath)
    if morph:
        pos = bb.add(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), "VEC3", minmax=True)
        zero = bb.add(np.zeros((3, 3)), "VEC3", minmax=True)
        prim = pygltflib.Primitive(
            attributes=pygltflib.Attributes(POSITION=pos),
            targets=[pygltflib.Attributes(POSITION=zero) for _ in morph],
        )
        gltf.meshes.append(
            pygltflib.Mesh(
                name="face",
                primitives=[prim],
                weights=[0.0] * len(morph),
                extras={"targetNames": [c.name for c in morph]},
            )
        )
        face = "face" if "face" not in nodes else "face_morphs"
        add_sampler(morph, node(face, mesh=len(gltf.meshes) - 1), "weights")
    anim.extras = {
        "toonface": {
            "version": 1,
            "fps": fps,
            "rig": take.rig,
            "meta": _json_safe({k: v for k, v in take.meta.items() if k not in ("gltf", "source", "format")}),
            "curves": {c.name: [_key_dict(k) for k in c.keys] for c in take.curves.values() if c.keys},
        }
    }
    gltf.animations = [anim]
    bb.finish()
    binary = path.suffix.lower() in (".glb", ".vrma")
    if not binary:
        gltf.convert_buffers(pygltflib.BufferFormat.DATAURI)
    with atomic_path(path) as tmp:
        if binary:
            gltf.save_binary(str(tmp))
        else:
            gltf.save_json(str(tmp))
    return path
