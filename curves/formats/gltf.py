"""glTF 2.0 animation (``.gltf``, ``.glb``, ``.vrma``) through pygltflib: reading and the conventions.

Writing is :mod:`curves.formats.gltf_write`.

Channels
    * node TRS: ``<node>.translation.x|y|z``, ``<node>.rotation.x|y|z|w``
      (the quaternion's components), ``<node>.scale.x|y|z``; ``<node>`` is the
      node's name (``node<i>`` if it has none);
    * morph-target weights: one channel per target, named by the mesh's
      ``extras.targetNames`` when present (``<node>.weights[<k>]`` otherwise),
      prefixed with ``<node>.`` when another animated mesh has a target of
      the same name (toonface writes channels with different key times to
      meshes of their own, whose names do not repeat);
    * VRM animation (``.vrma``) expressions: one channel per expression,
      named by it (``happy``), from its node's translation x as
      ``VRMC_vrm_animation`` defines; the skeleton (humanoid bones, their
      rest pose, lookAt) is kept in ``take.meta["vrma"]`` (:mod:`._vrma`),
      so that :mod:`.vrma_write` can write the file again.

Time
    glTF times are seconds; toonface keys are frames at ``take.fps``.  A
    file written by toonface records its fps; otherwise the fps is the
    smallest common rate on whose frame grid every key time lies (else the one
    with most keys on its grid, 30 if none has half of them).

Interpolation, exactly
    ``STEP`` -> constant keys; ``LINEAR`` -> linear keys (a rotation sampler's
    slerp becomes component-wise linear, noted in ``meta``); ``CUBICSPLINE``
    is a cubic Hermite spline with tangents ``a_k`` (in) and ``b_k`` (out) in
    value units per second.  A Hermite segment of length ``d`` seconds is the
    Bezier with control values ``v_k + d b_k / 3`` and ``v_{k+1} - d a_{k+1} / 3``
    at times one and two thirds along, i.e. toonface slopes ``b_k / fps``,
    ``a_{k+1} / fps`` with weight 1/3 (:func:`hermite_to_keys`,
    :func:`keys_to_hermite`).

Writing
    Curves sharing a glTF sampler (the three translation components, or the
    morph targets of one mesh) are put on the union of their key times by
    splitting their Hermite segments exactly; morph channels whose key times
    differ go to meshes of their own (``face``, ``face_2``, ...), so the file
    stores about as many keys as the curves have.  What glTF cannot hold is
    approximated and the exact keys are kept in ``animation.extras.toonface``
    (times, values, slopes, weights, tangent types, breakdown flags), which
    the reader restores when they still match the file's samples: a
    weighted Bezier segment is followed by Hermite pieces through exact
    points of it to 1e-3 (:mod:`curves.formats._gltf_spline`), a constant
    segment inside a cubic curve becomes a hold and a 0.01-frame ramp.  The
    morph meshes are one triangle each, their targets named by the channels,
    so Blender and three.js import them as shape keys.
    ``take.meta["gltf"]["stored_keys"]`` counts the keys the file stores (key
    times x curves of each sampler), whatever the extras restore.

Guarantees
    Exact Hermite <-> Bezier conversion and round trip, the real files load, bad
    input raises only ``ToonfaceError`` naming what is wrong: ``tests/test_formats_gltf.py``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib
from numpy.typing import NDArray

from common.errors import ToonfaceError
from curves.formats import _vrma
from curves.formats._files import read_input_bytes
from curves.formats._gltf_buffers import read_accessor
from curves.formats._gltf_spline import hermite_to_keys, keys_to_hermite
from curves.model import Curve, Key, Take

__all__ = ["TRS_COMPONENTS", "hermite_to_keys", "keys_to_hermite", "read_gltf"]

TRS_COMPONENTS = {"translation": "xyz", "rotation": "xyzw", "scale": "xyz"}
COMMON_RATES = (24.0, 25.0, 30.0, 48.0, 50.0, 60.0, 120.0)


# -- reading ----------------------------------------------------------------
def _load(path: Path) -> pygltflib.GLTF2:
    head = read_input_bytes(path)[:4]
    try:
        with warnings.catch_warnings():  # pygltflib warns about damage it then fails on, or ignores
            warnings.simplefilter("ignore")
            if head == b"glTF":
                gltf = pygltflib.GLTF2().load_binary(str(path))
            else:
                gltf = pygltflib.GLTF2().load_json(str(path))
    except Exception as exc:  # pygltflib raises anything from struct.error to KeyError
        raise ToonfaceError(f"not a readable glTF file ({type(exc).__name__}: {exc})", path=path) from None
    if gltf is None:
        raise ToonfaceError("not a readable glTF file", path=path)
    return gltf


def _infer_fps(times: NDArray[np.float64]) -> float:
    """The smallest common rate putting every key on a frame; else the one putting most there."""
    share = []
    for rate in COMMON_RATES:
        f = times * rate
        on = float(np.mean(np.abs(f - np.round(f)) < 1e-3))
        if on == 1.0:
            return rate
        share.append(on)
    best = int(np.argmax(share))
    return COMMON_RATES[best] if share[best] >= 0.5 else 30.0


def _node_names(gltf: pygltflib.GLTF2) -> list[str]:
    names: list[str] = []
    seen: set[str] = set()
    for i, n in enumerate(gltf.nodes):
        name = n.name if isinstance(n.name, str) and n.name else f"node{i}"
        if name in seen:
            name = f"{name}_{i}"
        seen.add(name)
        names.append(name)
    return names


def _target_names(gltf: pygltflib.GLTF2, node: int) -> list[str] | None:
    mesh_i = gltf.nodes[node].mesh
    if mesh_i is None or not 0 <= mesh_i < len(gltf.meshes):
        return None
    mesh = gltf.meshes[mesh_i]
    for holder in (mesh, *(mesh.primitives or [])):
        names = (holder.extras or {}).get("targetNames") if isinstance(holder.extras, dict) else None
        if isinstance(names, list) and all(isinstance(x, str) for x in names):
            return names
    return None


def _shared_target_names(gltf: pygltflib.GLTF2, weight_nodes: list[int]) -> set[str]:
    """Target names that more than one of the animated meshes has (their channels get node prefixes)."""
    seen: dict[str, int] = {}
    for node in dict.fromkeys(weight_nodes):
        for name in set(_target_names(gltf, node) or []):
            seen[name] = seen.get(name, 0) + 1
    return {name for name, n in seen.items() if n > 1}


def _morph_count(gltf: pygltflib.GLTF2, node: int) -> int | None:
    mesh_i = gltf.nodes[node].mesh
    if mesh_i is None or not 0 <= mesh_i < len(gltf.meshes):
        return None
    prims = gltf.meshes[mesh_i].primitives or []
    return len(prims[0].targets or []) if prims else None


def read_gltf(
    path: str | Path, animation: int | str | None = None, fps: float | None = None, use_extras: bool = True
) -> Take:
    """Read one animation of a glTF/GLB/VRMA file.

    Parameters
    ----------
    path : str or Path
    animation : int or str, optional
        Index or name of the animation (default: the first).
    fps : float, optional
        Frame rate for the take's key times (default: recorded or inferred).
    use_extras : bool
        Restore the exact keys toonface keeps in ``extras`` (default True);
        the recorded fps is used either way.

    Raises
    ------
    ToonfaceError
        On a malformed file, naming the animation, channel or accessor.
    """
    path = Path(path)
    gltf = _load(path)
    anims = gltf.animations or []
    if not anims:
        raise ToonfaceError("has no animations", path=path)
    names = [a.name or f"animation{i}" for i, a in enumerate(anims)]
    if animation is None:
        ai = 0
    elif isinstance(animation, int):
        ai = animation
    else:
        ai = names.index(animation) if animation in names else -1
    if not 0 <= ai < len(anims):
        raise ToonfaceError(f"no animation {animation!r}; it has {', '.join(names)}", path=path)
    anim = anims[ai]
    extras = anim.extras.get("toonface") if isinstance(anim.extras, dict) else None
    extras = extras if isinstance(extras, dict) else None
    cache: dict[int, bytes] = {}
    node_names = _node_names(gltf)
    raw: list[tuple[str, str, int, NDArray[np.float64], NDArray[np.float64], str]] = []
    approximated: list[str] = []
    all_times: list[NDArray[np.float64]] = []
    for ci, ch in enumerate(anim.channels or []):
        where = f"animation {names[ai]!r} channel {ci}"
        tgt = ch.target
        if tgt is None or tgt.node is None:
            approximated.append(f"{where}: no target node, skipped")
            continue
        if not 0 <= tgt.node < len(gltf.nodes):
            raise ToonfaceError(f"{where} targets missing node {tgt.node}", path=path)
        if tgt.path not in (*TRS_COMPONENTS, "weights"):
            approximated.append(f"{where}: path {tgt.path!r} skipped")
            continue
        if not isinstance(ch.sampler, int) or not 0 <= ch.sampler < len(anim.samplers or []):
            raise ToonfaceError(f"{where} refers to missing sampler {ch.sampler}", path=path)
        smp = anim.samplers[ch.sampler]
        interp = smp.interpolation or "LINEAR"
        if interp not in ("LINEAR", "STEP", "CUBICSPLINE"):
            raise ToonfaceError(f"{where}: unknown interpolation {interp!r}", path=path)
        times = read_accessor(gltf, smp.input, path, cache)
        if times.shape[1] != 1 or times.shape[0] == 0:
            raise ToonfaceError(
                f"{where}: input accessor {smp.input} must be non-empty SCALAR times", path=path
            )
        times = times[:, 0]
        bad = np.flatnonzero(np.diff(times) <= 0)
        if bad.size:
            raise ToonfaceError(
                f"{where}: key {int(bad[0]) + 1} time {times[bad[0] + 1]:g} s does not come after "
                f"{times[bad[0]]:g} s (input accessor {smp.input})",
                path=path,
            )
        out = read_accessor(gltf, smp.output, path, cache)
        n = times.size
        per_key = 3 if interp == "CUBICSPLINE" else 1
        if tgt.path == "weights":
            total = out.size
            ntarget = _morph_count(gltf, tgt.node) or (total // (n * per_key) if n else 0)
            if ntarget == 0 or total != n * per_key * ntarget:
                raise ToonfaceError(
                    f"{where}: output accessor {smp.output} has {total} values, expected "
                    f"{n} keys x {per_key} x {ntarget} morph targets (accessor count mismatch)",
                    path=path,
                )
            out = out.reshape(n * per_key, ntarget)
        else:
            ncomp = len(TRS_COMPONENTS[tgt.path])
            if out.shape != (n * per_key, ncomp):
                raise ToonfaceError(
                    f"{where}: output accessor {smp.output} has {out.shape[0]} x {out.shape[1]} values, "
                    f"expected {n * per_key} x {ncomp} for {n} {interp} keys (accessor count mismatch)",
                    path=path,
                )
        if tgt.path == "rotation" and interp == "LINEAR":
            approximated.append(f"{node_names[tgt.node]}.rotation: slerp read as component-wise linear")
        raw.append((node_names[tgt.node], tgt.path, tgt.node, times, out, interp))
        all_times.append(times)

    if fps is None:
        rec = extras.get("fps") if extras else None
        ok = isinstance(rec, (int, float)) and not isinstance(rec, bool) and math.isfinite(rec) and rec > 0
        fps = float(rec) if ok else _infer_fps(np.concatenate(all_times) if all_times else np.zeros(1))
    expressions = _vrma.expressions(gltf)
    curves: dict[str, Curve] = {}
    channels: dict[str, dict[str, Any]] = {}
    shared = _shared_target_names(gltf, [r[2] for r in raw if r[1] == "weights"])
    for node_name, tpath, node, times, out, interp in raw:
        if tpath == "weights":
            targets = _target_names(gltf, node)
            labels = [
                (targets[k] if targets and k < len(targets) else f"weights[{k}]") for k in range(out.shape[1])
            ]
            if not targets or shared & set(labels):
                labels = [f"{node_name}.{lab}" for lab in labels]
        elif tpath == "translation" and node in expressions:
            labels = [expressions[node], None, None]  # VRMA: an expression's weight is its node's x
        else:
            labels = [f"{node_name}.{tpath}.{c}" for c in TRS_COMPONENTS[tpath]]
        frames = times * fps
        snapped = np.round(frames)
        frames = np.where(np.abs(frames - snapped) < 1e-4, snapped, frames)
        for k, label in enumerate(labels):
            if label is None:
                continue
            if label in curves:
                raise ToonfaceError(f"channel {label!r} is animated twice", path=path)
            curves[label] = _curve(label, frames, out, k, interp, fps)
            channels[label] = {
                "node": node, "path": tpath, "component": k, "interpolation": interp, "keys": int(times.size),
            }  # fmt: skip
    meta: dict[str, Any] = {
        "source": str(path),
        "format": "gltf",
        "animation": names[ai],
        "animations": names,
        "gltf": {
            "channels": channels,
            "approximated": approximated,
            "stored_keys": sum(ch["keys"] for ch in channels.values()),
        },
    }
    vrma = _vrma.skeleton(gltf, node_names)
    if vrma is not None:
        meta["vrma"] = vrma
    rig = "gltf"
    if extras and use_extras:
        curves, restored = _restore(curves, extras, fps, path)
        meta["gltf"]["restored_from_extras"] = restored
        if isinstance(extras.get("meta"), dict):
            meta = {**extras["meta"], **meta}
        rig = str(extras.get("rig", rig))
    try:
        return Take(curves, fps=float(fps), rig=rig, meta=meta)
    except ToonfaceError as exc:
        raise ToonfaceError(str(exc), path=path) from None


def _curve(
    name: str, frames: NDArray[np.float64], out: NDArray[np.float64], k: int, interp: str, fps: float
) -> Curve:
    n = frames.size
    if interp == "CUBICSPLINE":
        trip = out.reshape(n, 3, -1)[:, :, k]
        keys = hermite_to_keys(frames / fps, trip[:, 1], trip[:, 0], trip[:, 2], fps)
        # keep the snapped frame numbers rather than frames/fps*fps
        return Curve(name, [replace(kk, time=float(f)) for f, kk in zip(frames, keys, strict=True)])
    v = out[:, k]
    if interp == "STEP":
        keys = [
            Key(float(f), float(x), "constant", 0.0, 0.0, tangent_type="step")
            for f, x in zip(frames, v, strict=True)
        ]
        return Curve(name, keys)
    sec = np.diff(v) / np.diff(frames) if n > 1 else np.zeros(0)
    ins = np.concatenate([[sec[0] if n > 1 else 0.0], sec])
    outs = np.concatenate([sec, [sec[-1] if n > 1 else 0.0]])
    return Curve(
        name,
        [
            Key(float(f), float(x), "linear", float(a), float(b), tangent_type="linear")
            for f, x, a, b in zip(frames, v, ins, outs, strict=True)
        ],
    )


def _restore(
    curves: dict[str, Curve], extras: dict[str, Any], fps: float, path: Path
) -> tuple[dict[str, Curve], list[str]]:
    """Swap in the exact keys kept in extras where they still match the file's samples."""
    from curves.formats.canonical import take_from_json

    kept = extras.get("curves")
    if not isinstance(kept, dict):
        return curves, []
    doc = {
        "format": "toonface-take",
        "fps": fps,
        "curves": [{"name": n, "keys": kept[n]} for n in curves if n in kept],
    }
    try:
        exact = take_from_json(doc, path)
    except ToonfaceError:
        return curves, []  # extras damaged: the glTF data stand
    rec = extras.get("tolerance", 0.0)
    spline_tol = float(rec) if isinstance(rec, (int, float)) and math.isfinite(rec) and rec >= 0 else 0.0
    restored = []
    out = dict(curves)
    for name, c in exact.curves.items():
        g = curves[name]
        ft = g.times
        # float32 times: compare at the exact key time when one is within reach
        idx = np.clip(np.searchsorted(c.times, ft), 0, len(c) - 1)
        near = np.abs(c.times[idx] - ft) < 1e-3
        idx2 = np.clip(idx - 1, 0, len(c) - 1)
        near2 = np.abs(c.times[idx2] - ft) < 1e-3
        at = np.where(near, c.times[idx], np.where(near2, c.times[idx2], ft))
        # at a key the file holds the key's value (float32, ~1e-7); between keys, where
        # the writer followed a weighted segment, the spline is within its recorded tolerance
        scale = max(1.0, float(np.ptp(c.values)), float(np.abs(c.values).max()))
        tol = np.where(near | near2, 1e-4, 2.0 * spline_tol + 1e-4) * scale
        if np.all(np.abs(c.evaluate(at) - g.values) <= tol):
            out[name] = c
            restored.append(name)
    # the take's own channel order (the file groups channels by their key times)
    order = [n for n in kept if n in out] + [n for n in out if n not in kept]
    return {n: out[n] for n in order}, restored
