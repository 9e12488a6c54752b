"""Lottie JSON (read): After Effects keys with bezier eases and holds (bodymovin export).

A Lottie file is a composition (``fr`` frames per second, ``layers``, and
``assets`` holding precompositions).  An animated property is
``{"a": 1, "k": [keyframe, ...]}``; keyframe ``j`` has time ``t`` (frames),
value ``s`` (a list), optionally ``h: 1`` (hold until the next key) and the
ease of the segment to the next key: ``o`` (out of this key) and ``i`` (into
the next), each with ``x`` and ``y`` (a number or one per dimension)
normalized to the segment: with duration ``D`` and value change ``dv``, the
segment is the cubic Bezier with control points ``(t, v)``,
``(t + o.x D, v + o.y dv)``, ``(t + i.x D, v + i.y dv)``, ``(t + D, v + dv)``.
In toonface's terms the key's out tangent has weight ``o.x`` and slope
``o.y dv / (o.x D)``; the next key's in tangent weight ``1 - i.x`` and slope
``(1 - i.y) dv / ((1 - i.x) D)``.

Channels are named by layer and property path, one per dimension:
``Tongue/transform/position.y``, ``mouth/shapes/Group 1/fill/color.r``,
``eyes/transform/opacity``; layers of a precomposition are prefixed with the
precomposition layer's name, and their times mapped by its start time and
stretch.  Shape-path keys (``ks`` of a path: vertex lists) are not scalar
curves and are skipped; position keys' spatial tangents (``to``/``ti``) are
ignored (each dimension is its own curve); both are counted in
``take.meta["lottie"]``.

Evaluation
    An ease's handles stay inside its segment (``0 <= x <= 1``), so
    :meth:`curves.model.Curve.evaluate` (Blender's evaluation) gives
    exactly After Effects' curve; ``tests/test_formats_lottie.py`` checks it
    against a direct implementation of the ease (``test_eases_evaluate_as_after_effects``).

Guarantees
    Every Noto emoji face loads (``test_every_noto_file_loads``); a bad or
    damaged document raises only :class:`~common.errors.ToonfaceError` naming
    the property and key (``test_bad_lottie_names_property_and_key``,
    ``test_fuzzed_lottie_raises_only_toonface_error``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from common.errors import ToonfaceError
from curves.model import Curve, Key, Take

__all__ = ["is_lottie", "read_lottie"]

PROPERTY_NAMES = {
    "p": "position",
    "a": "anchor",
    "s": "scale",
    "r": "rotation",
    "o": "opacity",
    "sk": "skew",
    "sa": "skewAxis",
    "px": "position.x",
    "py": "position.y",
    "pz": "position.z",
    "rx": "rotationX",
    "ry": "rotationY",
    "rz": "rotationZ",
    "or": "orientation",
    "c": "color",
    "w": "width",
    "e": "end",
    "so": "startOpacity",
    "eo": "endOpacity",
    "sr": "startRoundness",
    "ir": "innerRadius",
    "or_": "outerRadius",
    "pt": "points",
    "is": "innerRoundness",
    "os": "outerRoundness",
}
SHAPE_NAMES = {"tr": "transform", "fl": "fill", "st": "stroke", "el": "ellipse", "rc": "rect", "tm": "trim"}
OVERRIDES = {("el", "s"): "size", ("rc", "s"): "size", ("rc", "r"): "roundness", ("tm", "s"): "start",
             ("tm", "o"): "offset"}  # fmt: skip
SUFFIXES = {"color": "rgba"}
MIN_WEIGHT = 1e-9  # a zero-length handle with a value offset: AE's vertical ease


def is_lottie(obj: Any) -> bool:
    """Whether a parsed JSON document looks like a Lottie animation."""
    return isinstance(obj, dict) and "layers" in obj and "fr" in obj


class _Reader:
    def __init__(self, path: Path, fps: float) -> None:
        self.path = path
        self.fps = fps
        self.curves: dict[str, Curve] = {}
        self.stats = dict.fromkeys(
            ("properties", "shape_paths_skipped", "spatial_tangents_ignored", "time_remap_ignored"), 0
        )

    def err(self, where: str, msg: str) -> ToonfaceError:
        return ToonfaceError(f"{where}: {msg}", path=self.path)

    # -- structure ------------------------------------------------------
    def layers(
        self, layers: Any, prefix: str, offset: float, stretch: float, assets: dict, depth: int
    ) -> None:
        if not isinstance(layers, list):
            raise self.err(prefix or "top level", "layers must be a list")
        if depth > 8:
            raise self.err(prefix, "precompositions nested more than 8 deep (a cycle?)")
        seen: dict[str, int] = {}
        for li, layer in enumerate(layers):
            if not isinstance(layer, dict):
                raise self.err(f"{prefix}layer {li}", "is not an object")
            name = str(layer.get("nm") or f"layer{li}").replace("/", "_")
            if name in seen:
                name = f"{name}#{layer.get('ind', li)}"
            seen[name] = li
            lname = prefix + name
            if isinstance(layer.get("ks"), dict):
                # a 2D layer (ddd 0) ignores the z of its position, anchor and scale
                kind = "tr3" if layer.get("ddd") == 1 else "tr"
                self.props(layer["ks"], f"{lname}/transform", kind, offset, stretch)
            if isinstance(layer.get("shapes"), list):
                self.shapes(layer["shapes"], f"{lname}/shapes", offset, stretch)
            if "tm" in layer:
                self.stats["time_remap_ignored"] += 1
            ref = layer.get("refId")
            if layer.get("ty") == 0 and isinstance(ref, str) and ref in assets:
                st = self.number(layer.get("st", 0.0), lname, "st")
                sr = self.number(layer.get("sr", 1.0), lname, "sr")
                self.layers(assets[ref], f"{lname}/", offset + stretch * st, stretch * sr, assets, depth + 1)

    def shapes(self, items: list, path: str, offset: float, stretch: float) -> None:
        seen: set[str] = set()
        for si, item in enumerate(items):
            if not isinstance(item, dict):
                continue
            ty = str(item.get("ty", ""))
            name = str(item.get("nm") or SHAPE_NAMES.get(ty, ty or f"item{si}")).replace("/", "_")
            if name in seen:
                name = f"{name}#{si}"
            seen.add(name)
            if ty == "gr" and isinstance(item.get("it"), list):
                self.shapes(item["it"], f"{path}/{name}", offset, stretch)
            else:
                self.props(item, f"{path}/{name}", ty, offset, stretch)

    def number(self, x: Any, where: str, what: str) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise self.err(where, f"{what} {x!r} is not a finite number")
        return float(x)

    def props(self, obj: dict, path: str, kind: str, offset: float, stretch: float) -> None:
        for key, prop in obj.items():
            if not isinstance(prop, dict):
                continue
            pname = OVERRIDES.get((kind, key)) or PROPERTY_NAMES.get(key)
            if pname is None:
                if key == "ks" and prop.get("a") == 1:
                    self.stats["shape_paths_skipped"] += 1
                continue
            if key == "p" and prop.get("s") is True:  # separated dimensions
                for sub in ("x", "y", "z"):
                    if isinstance(prop.get(sub), dict) and prop[sub].get("a") == 1:
                        self.prop(prop[sub], f"{path}/position.{sub}", [""], offset, stretch)
                continue
            if prop.get("a") == 1:
                suffix = SUFFIXES.get(pname, "xyz")
                two_d = kind == "tr" and key in ("p", "a", "s")
                self.prop(prop, f"{path}/{pname}", suffix, offset, stretch, max_dims=2 if two_d else None)

    # -- one animated property -------------------------------------------
    def prop(
        self, prop: dict, name: str, suffix: Any, offset: float, stretch: float, max_dims: int | None = None
    ) -> None:
        kfs = prop.get("k")
        if not isinstance(kfs, list) or not kfs:
            raise self.err(name, "animated property has no keyframe list")
        if any(isinstance(k, dict) and isinstance(k.get("s"), list) and k["s"] and isinstance(k["s"][0], dict)
               for k in kfs):  # fmt: skip
            self.stats["shape_paths_skipped"] += 1
            return
        self.stats["properties"] += 1
        times: list[float] = []
        values: list[list[float]] = []
        for j, kf in enumerate(kfs):
            where = f"{name} key {j}"
            if not isinstance(kf, dict):
                raise self.err(where, "keyframe is not an object")
            if "t" not in kf:
                raise self.err(where, "keyframe has no time t")
            times.append(offset + stretch * self.number(kf["t"], where, "time"))
            s = kf.get("s")
            if s is None and j > 0 and isinstance(kfs[j - 1], dict) and "e" in kfs[j - 1]:
                s = kfs[j - 1]["e"]  # old exports: the end value sits on the previous key
            if s is None:
                raise self.err(where, "keyframe has no value s")
            s = s if isinstance(s, list) else [s]
            values.append([self.number(x, where, "value") for x in s])
            if "to" in kf or "ti" in kf:
                self.stats["spatial_tangents_ignored"] += 1
        dims = len(values[0])
        for j, v in enumerate(values):
            if len(v) != dims:
                raise self.err(f"{name} key {j}", f"value has {len(v)} dimensions, key 0 has {dims}")
        for j in range(1, len(times)):
            if not times[j] > times[j - 1]:
                raise self.err(
                    f"{name} key {j}",
                    f"time {times[j]:g} does not come after {times[j - 1]:g} (times must increase)",
                )
        for d in range(dims if max_dims is None else min(dims, max_dims)):
            label = name if dims == 1 else f"{name}.{suffix[d] if d < len(suffix) else d}"
            if label in self.curves:
                label = f"{label}#{len(self.curves)}"
            self.curves[label] = self.curve(label, kfs, times, [v[d] for v in values], d)

    def ease(self, kf: dict, side: str, d: int, where: str) -> tuple[float, float] | None:
        e = kf.get(side)
        if not isinstance(e, dict):
            return None
        out = []
        for axis in ("x", "y"):
            a = e.get(axis)
            if isinstance(a, list):
                if not a:
                    raise self.err(where, f"ease {side}.{axis} is empty")
                a = a[d] if d < len(a) else a[0]
            out.append(self.number(a, where, f"ease {side}.{axis}"))
        return out[0], out[1]

    def curve(self, label: str, kfs: list, times: list[float], vals: list[float], d: int) -> Curve:
        n = len(times)
        # per key: [interp, in_slope, out_slope, in_w, out_w, ttype]
        spec = [["bezier", 0.0, 0.0, 1 / 3, 1 / 3, "free"] for _ in range(n)]
        for j in range(n - 1):
            kf = kfs[j]
            where = f"{label} key {j}"
            dt, dv = times[j + 1] - times[j], vals[j + 1] - vals[j]
            o, i = self.ease(kf, "o", d, where), self.ease(kf, "i", d, where)
            if kf.get("h") == 1:
                spec[j][0], spec[j][2], spec[j][5] = "constant", 0.0, "step"
                continue
            if o is None or i is None:
                spec[j][0], spec[j][5] = "linear", "linear"
                spec[j][2] = spec[j + 1][1] = dv / dt
                continue
            ox, oy = min(max(o[0], 0.0), 1.0), o[1]
            ix, iy = min(max(i[0], 0.0), 1.0), i[1]
            wo, wi = max(ox, MIN_WEIGHT), max(1.0 - ix, MIN_WEIGHT)
            spec[j][4], spec[j][2] = wo, oy * dv / (wo * dt)
            spec[j + 1][3], spec[j + 1][1] = wi, (1.0 - iy) * dv / (wi * dt)
            if math.isclose(ox, oy) and math.isclose(ix, iy):
                spec[j][5] = "linear"
        keys: list[Key] = []
        for j in range(n):
            interp, s_in, s_out, w_in, w_out, tt = spec[j]
            keys.append(Key(times[j], vals[j], interp, s_in, s_out, w_in, w_out, tt))
        try:
            return Curve(label, keys)
        except ToonfaceError as exc:
            raise ToonfaceError(str(exc), path=self.path) from None


def read_lottie(path: str | Path, data: Any = None) -> Take:
    """Read a Lottie animation's keyed properties as curves.

    Parameters
    ----------
    path : str or Path
    data : dict, optional
        The parsed JSON, when the caller has it already.

    Returns
    -------
    Take
        Times in frames at the file's ``fr``; ``meta["lottie"]`` counts what
        was skipped or approximated; ``meta["credit"]`` is left to the caller.
    """
    from curves.formats.canonical import load_json

    path = Path(path)
    obj = load_json(path) if data is None else data
    if not is_lottie(obj):
        raise ToonfaceError("not a Lottie animation (no fr and layers)", path=path)
    reader = _Reader(path, 0.0)
    fps = reader.number(obj["fr"], "top level", "fr")
    if fps <= 0:
        raise ToonfaceError(f"frame rate fr {fps:g} must be positive", path=path)
    assets = {
        a["id"]: a["layers"]
        for a in (obj.get("assets") or [])
        if isinstance(a, dict) and isinstance(a.get("id"), str) and isinstance(a.get("layers"), list)
    }
    reader.fps = fps
    reader.layers(obj["layers"], "", 0.0, 1.0, assets, 0)
    meta = {
        "source": str(path),
        "format": "lottie",
        "name": str(obj.get("nm", "")),
        "in_frame": obj.get("ip"),
        "out_frame": obj.get("op"),
        "lottie": reader.stats,
    }
    return Take(reader.curves, fps=fps, rig="lottie", meta=meta)
