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
``(1 - i.y) dv / ((1 - i.x) D)`` (:func:`eased_curve`).  The mapping is
linear in the values: any ``a v + b`` of the keyed values eases the same way,
which is what lets :mod:`curves.library` key a path's height with its ease.

Channels are named by layer and property path, one per dimension:
``Tongue/transform/position.y``, ``mouth/shapes/Group 1/fill/color.r``,
``eyes/transform/opacity``; layers of a precomposition are prefixed with the
precomposition layer's name, and their times mapped by its start time and
stretch (:func:`lottie_layers`).  Shape-path keys (``ks`` of a path: vertex
lists) are not scalar curves and are skipped here (:mod:`curves.library`
reads them as features); position keys' spatial tangents (``to``/``ti``)
are ignored (each dimension is its own curve), and so are expressions (the
keyed values are read, the script is not run); all three are counted in
``take.meta["lottie"]``.

Evaluation
    An ease's handles stay inside its segment (``0 <= x <= 1``), so
    :meth:`curves.model.Curve.evaluate` (Blender's evaluation) gives
    exactly After Effects' curve; ``tests/test_formats_lottie.py`` checks it
    against a direct implementation of the ease (``test_eases_evaluate_as_after_effects``,
    ``test_every_ease_becomes_the_exact_tangent``).  A zero-length handle
    with a value offset (AE's vertical ease) gets the weight ``MIN_WEIGHT``.

Guarantees
    Every Noto emoji face loads (``test_every_noto_file_loads``); a bad or
    damaged document raises only :class:`~common.errors.ToonfaceError` naming
    the property and key (``test_bad_lottie_names_property_and_key``,
    ``test_fuzzed_lottie_raises_only_toonface_error``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from common.errors import ToonfaceError
from curves.model import Curve, Key, Take

__all__ = [
    "LottieLayer",
    "eased_curve",
    "is_expression",
    "is_lottie",
    "keyframe_list",
    "lottie_layers",
    "read_lottie",
    "transform_curves",
]

PROPERTY_NAMES = {
    "p": "position", "a": "anchor", "s": "scale", "r": "rotation", "o": "opacity", "sk": "skew",
    "sa": "skewAxis", "px": "position.x", "py": "position.y", "pz": "position.z", "rx": "rotationX",
    "ry": "rotationY", "rz": "rotationZ", "or": "orientation", "c": "color", "w": "width", "e": "end",
    "so": "startOpacity", "eo": "endOpacity", "sr": "startRoundness", "ir": "innerRadius",
    "or_": "outerRadius", "pt": "points", "is": "innerRoundness", "os": "outerRoundness",
}  # fmt: skip
SHAPE_NAMES = {"tr": "transform", "fl": "fill", "st": "stroke", "el": "ellipse", "rc": "rect", "tm": "trim"}
OVERRIDES = {("el", "s"): "size", ("rc", "s"): "size", ("rc", "r"): "roundness", ("tm", "s"): "start",
             ("tm", "o"): "offset"}  # fmt: skip
SUFFIXES = {"color": "rgba"}
MIN_WEIGHT = 1e-9  # a zero-length handle with a value offset: AE's vertical ease
MAX_DEPTH = 8


@dataclass(frozen=True)
class LottieLayer:
    """One layer, from the top composition or a precomposition.

    ``name`` is its ``nm`` as written; ``label`` the channel prefix
    :func:`read_lottie` gives its curves (precomposition prefix, ``/``
    replaced, a repeated name suffixed ``#ind``); a key at layer frame ``t``
    sits at top-composition frame ``offset + stretch * t``.  ``parent`` and
    ``container`` are indices into :func:`lottie_layers`' list: the layer it
    is parented to (same composition) and the precomposition layer showing
    its composition (None at the top).
    """

    name: str
    label: str
    data: dict[str, Any]
    offset: float
    stretch: float
    parent: int | None = None
    container: int | None = None


def is_lottie(obj: Any) -> bool:
    """Whether a parsed JSON document looks like a Lottie animation."""
    return isinstance(obj, dict) and "layers" in obj and "fr" in obj


def is_expression(prop: Any) -> bool:
    """Whether an animatable property is driven by an After Effects expression (``x`` holds a script)."""
    return isinstance(prop, dict) and isinstance(prop.get("x"), str) and bool(prop["x"].strip())


def _number(path: Path, x: Any, where: str, what: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise ToonfaceError(f"{where}: {what} {x!r} is not a finite number", path=path)
    return float(x)


def lottie_layers(obj: dict[str, Any], path: str | Path) -> list[LottieLayer]:
    """Every layer of the document, precompositions expanded (depth-first, file order).

    Raises :class:`ToonfaceError` naming the file and layer for a layer list
    that is not a list, a layer that is not an object, a non-numeric ``st``/``sr``
    and precompositions nested more than ``MAX_DEPTH`` deep
    (``test_bad_lottie_names_property_and_key``).
    """
    path = Path(path)
    assets = {
        a["id"]: a["layers"]
        for a in (obj.get("assets") or [])
        if isinstance(a, dict) and isinstance(a.get("id"), str) and isinstance(a.get("layers"), list)
    }
    out: list[LottieLayer] = []

    def walk(layers: Any, prefix: str, offset: float, stretch: float, depth: int, box: int | None) -> None:
        if not isinstance(layers, list):
            raise ToonfaceError(f"{prefix or 'top level'}: layers must be a list", path=path)
        if depth > MAX_DEPTH:
            raise ToonfaceError(f"{prefix}: precompositions nested more than 8 deep (a cycle?)", path=path)
        seen: set[str] = set()
        by_ind: dict[Any, int] = {}
        mine: list[int] = []
        for li, layer in enumerate(layers):
            if not isinstance(layer, dict):
                raise ToonfaceError(f"{prefix}layer {li}: is not an object", path=path)
            raw = str(layer.get("nm") or f"layer{li}")
            name = raw.replace("/", "_")
            if name in seen:
                name = f"{name}#{layer.get('ind', li)}"
            seen.add(name)
            label = prefix + name
            here = len(out)
            out.append(LottieLayer(raw, label, layer, offset, stretch, None, box))
            mine.append(here)
            if isinstance(layer.get("ind"), (int, float)):
                by_ind.setdefault(layer["ind"], here)
            ref = layer.get("refId")
            if layer.get("ty") == 0 and isinstance(ref, str) and ref in assets:
                st = _number(path, layer.get("st", 0.0), label, "st")
                sr = _number(path, layer.get("sr", 1.0), label, "sr")
                walk(assets[ref], f"{label}/", offset + stretch * st, stretch * sr, depth + 1, here)
        for i in mine:
            par = out[i].data.get("parent")
            j = by_ind.get(par) if isinstance(par, (int, float)) else None
            if j is not None and j != i:
                out[i] = replace(out[i], parent=j)

    walk(obj.get("layers"), "", 0.0, 1.0, 0, None)
    return out


def keyframe_list(
    prop: dict[str, Any], name: str, path: str | Path, offset: float = 0.0, stretch: float = 1.0
) -> tuple[list[dict[str, Any]], list[float], list[Any]]:
    """An animated property's keyframes, their top-composition times and their raw values.

    A value is the key's ``s`` (or, in old exports, the previous key's ``e``),
    unconverted.  Times must be finite and increase; a key without a time or
    value raises naming the property and key (``test_bad_lottie_names_property_and_key``).
    """
    path = Path(path)
    kfs = prop.get("k")
    if not isinstance(kfs, list) or not kfs:
        raise ToonfaceError(f"{name}: animated property has no keyframe list", path=path)
    times: list[float] = []
    values: list[Any] = []
    for j, kf in enumerate(kfs):
        where = f"{name} key {j}"
        if not isinstance(kf, dict):
            raise ToonfaceError(f"{where}: keyframe is not an object", path=path)
        if "t" not in kf:
            raise ToonfaceError(f"{where}: keyframe has no time t", path=path)
        times.append(offset + stretch * _number(path, kf["t"], where, "time"))
        s = kf.get("s")
        if s is None and j > 0 and isinstance(kfs[j - 1], dict) and "e" in kfs[j - 1]:
            s = kfs[j - 1]["e"]  # old exports: the end value sits on the previous key
        if s is None:
            raise ToonfaceError(f"{where}: keyframe has no value s", path=path)
        values.append(s)
        if j and not times[j] > times[j - 1]:
            raise ToonfaceError(
                f"{where}: time {times[j]:g} does not come after {times[j - 1]:g} (times must increase)",
                path=path,
            )
    return kfs, times, values


def _ease(path: Path, kf: dict, side: str, d: int, where: str) -> tuple[float, float] | None:
    e = kf.get(side)
    if not isinstance(e, dict):
        return None
    out = []
    for axis in ("x", "y"):
        a = e.get(axis)
        if isinstance(a, list):
            if not a:
                raise ToonfaceError(f"{where}: ease {side}.{axis} is empty", path=path)
            a = a[d] if d < len(a) else a[0]
        out.append(_number(path, a, where, f"ease {side}.{axis}"))
    return out[0], out[1]


def eased_curve(
    label: str, kfs: list[dict[str, Any]], times: list[float], vals: list[float], path: str | Path, d: int = 0
) -> Curve:
    """The curve through ``(times[j], vals[j])`` with keyframe ``kfs[j]``'s ease (dimension ``d``).

    A hold key (``h: 1``) leaves a constant segment; a key without ``o``/``i``
    a linear one; otherwise the segment is the Bezier of the module docstring:
    out weight ``o.x``, out slope ``o.y dv / (o.x D)``, in weight ``1 - i.x``,
    in slope ``(1 - i.y) dv / ((1 - i.x) D)``, with ``x`` clipped to [0, 1].
    ``tests/test_formats_lottie.py``: ``test_every_ease_becomes_the_exact_tangent``,
    ``test_hold_keys_ease_weights_and_names``.
    """
    path = Path(path)
    n = len(times)
    # per key: [interp, in_slope, out_slope, in_w, out_w, ttype]
    spec: list[list[Any]] = [["bezier", 0.0, 0.0, 1 / 3, 1 / 3, "free"] for _ in range(n)]
    for j in range(n - 1):
        kf = kfs[j]
        where = f"{label} key {j}"
        dt, dv = times[j + 1] - times[j], vals[j + 1] - vals[j]
        o, i = _ease(path, kf, "o", d, where), _ease(path, kf, "i", d, where)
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
    keys = [Key(times[j], vals[j], *spec[j]) for j in range(n)]
    try:
        return Curve(label, keys)
    except ToonfaceError as exc:
        raise ToonfaceError(str(exc), path=path) from None


class _Reader:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.curves: dict[str, Curve] = {}
        self.stats = dict.fromkeys(
            ("properties", "shape_paths_skipped", "spatial_tangents_ignored", "time_remap_ignored",
             "expressions_ignored"), 0)  # fmt: skip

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

    def props(self, obj: dict, path: str, kind: str, offset: float, stretch: float) -> None:
        for key, prop in obj.items():
            if not isinstance(prop, dict):
                continue
            self.stats["expressions_ignored"] += is_expression(prop)
            pname = OVERRIDES.get((kind, key)) or PROPERTY_NAMES.get(key)
            if pname is None:
                if key == "ks" and prop.get("a") == 1:
                    self.stats["shape_paths_skipped"] += 1
                continue
            if key == "p" and prop.get("s") is True:  # separated dimensions
                for sub in ("x", "y", "z"):
                    if isinstance(prop.get(sub), dict) and prop[sub].get("a") == 1:
                        self.stats["expressions_ignored"] += is_expression(prop[sub])
                        self.prop(prop[sub], f"{path}/position.{sub}", [""], offset, stretch)
                continue
            if prop.get("a") == 1:
                suffix = SUFFIXES.get(pname, "xyz")
                two_d = kind == "tr" and key in ("p", "a", "s")
                self.prop(prop, f"{path}/{pname}", suffix, offset, stretch, max_dims=2 if two_d else None)

    def prop(
        self, prop: dict, name: str, suffix: Any, offset: float, stretch: float, max_dims: int | None = None
    ) -> None:
        kfs = prop.get("k")
        if not isinstance(kfs, list) or not kfs:
            raise ToonfaceError(f"{name}: animated property has no keyframe list", path=self.path)
        if any(isinstance(k, dict) and isinstance(k.get("s"), list) and k["s"] and isinstance(k["s"][0], dict)
               for k in kfs):  # fmt: skip
            self.stats["shape_paths_skipped"] += 1
            return
        self.stats["properties"] += 1
        kfs, times, raw = keyframe_list(prop, name, self.path, offset, stretch)
        values: list[list[float]] = []
        for j, s in enumerate(raw):
            s = s if isinstance(s, list) else [s]
            values.append([_number(self.path, x, f"{name} key {j}", "value") for x in s])
            if "to" in kfs[j] or "ti" in kfs[j]:
                self.stats["spatial_tangents_ignored"] += 1
        dims = len(values[0])
        for j, v in enumerate(values):
            if len(v) != dims:
                raise ToonfaceError(f"{name} key {j}: value has {len(v)} dimensions, key 0 has {dims}",
                                    path=self.path)  # fmt: skip
        for d in range(dims if max_dims is None else min(dims, max_dims)):
            label = name if dims == 1 else f"{name}.{suffix[d] if d < len(suffix) else d}"
            if label in self.curves:
                label = f"{label}#{len(self.curves)}"
            self.curves[label] = eased_curve(label, kfs, times, [v[d] for v in values], self.path, d)


def _layer_kind(layer: dict[str, Any]) -> str:
    # a 2D layer (ddd 0) ignores the z of its position, anchor and scale
    return "tr3" if layer.get("ddd") == 1 else "tr"


def transform_curves(layer: LottieLayer, path: str | Path) -> dict[str, Curve]:
    """The keyed transform properties of one layer, named ``transform/position.x`` and so on.

    The same curves :func:`read_lottie` makes for the layer, without the layer
    prefix (``test_transform_curves_are_read_lotties``).
    """
    reader = _Reader(Path(path))
    if isinstance(layer.data.get("ks"), dict):
        reader.props(layer.data["ks"], "transform", _layer_kind(layer.data), layer.offset, layer.stretch)
    return reader.curves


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
    fps = _number(path, obj["fr"], "top level", "fr")
    if fps <= 0:
        raise ToonfaceError(f"frame rate fr {fps:g} must be positive", path=path)
    reader = _Reader(path)
    for layer in lottie_layers(obj, path):
        if isinstance(layer.data.get("ks"), dict):
            kind = _layer_kind(layer.data)
            reader.props(layer.data["ks"], f"{layer.label}/transform", kind, layer.offset, layer.stretch)
        if isinstance(layer.data.get("shapes"), list):
            reader.shapes(layer.data["shapes"], f"{layer.label}/shapes", layer.offset, layer.stretch)
        if "tm" in layer.data:
            reader.stats["time_remap_ignored"] += 1
    meta = {
        "source": str(path),
        "format": "lottie",
        "name": str(obj.get("nm", "")),
        "in_frame": obj.get("ip"),
        "out_frame": obj.get("op"),
        "lottie": reader.stats,
    }
    return Take(reader.curves, fps=fps, rig="lottie", meta=meta)
