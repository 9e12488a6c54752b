"""Flare (read): 2Dimensions' binary ``.flr`` character files (Rive's predecessor).

Layout, as the MIT reader in 2d-inc/Flare-Flutter (``flare_flutter/lib/base``)
reads it; every number little-endian, a string a u32 byte count and UTF-8:
``FLARE``, a u32 version, then blocks (u8 type, u32 length, contents).  The
artboards block (115) holds a u16 count and artboard blocks (114): name,
translation, width, height, origin, clip flag and color (41 bytes after the
name), then a components block (1: u16 count, one block per component, each
starting with the component's name) and an animations block (8: u16 count,
animation blocks 7).  Files from before artboards hold those two blocks at
the top level (one unnamed artboard).  An animation has a name, u8 fps,
f32 duration, u8 loop flag, then a u16 count of keyed components, each a
u16 component index (1-based; 0 is the artboard root) and a u16 count of
property blocks whose type is Flare's property type.  A property block has a
u16 key count and keys: f64 time in seconds, u8 interpolator (0 hold,
1 linear, 2 cubic followed by f32 ``x1 y1 x2 y2``) and an f32 value (i32 for
``intValue``; ``activeChild`` is f32 and ``boolValue``/``isCollisionEnabled`` a
u8, both without interpolator: held).  Bytes the runtime does not read (in
the shared files two f32 after each animation's keyed list) are skipped.

Channels are ``<componentName>.<property>`` with Flare's property names
(``eyelid_top_left.posX``, ``root_eyebrow_left.rotation`` in radians,
``mouth.scaleY``, ``eye_left.activeChild``); when keyed components share a
name, the first (by index) keeps it and the others add ``#<componentIndex>``,
the same in every animation of the file.  Keys sit at ``seconds * fps``
frames (snapped to whole frames within 1e-6); a key repeated at the same
frame with the same value (Teddy has 9, 2e-16 s apart) is merged.  Colors,
vertex lists, draw order, triggers and strings are not scalar curves: they
are skipped and counted in ``meta["flare"]["skipped"]``;
``meta["flare"]["components"]`` gives each channel's component index and
``meta["flare"]["nodes"]`` every component's name (index 1 first).  JSON
exports are not read (the shared files are all binary): a JSON file is an
error saying so.

Easing
    Flare's cubic is a CSS-style time ease: with ``u = (t - t0) / D`` the mix
    is ``y(s)`` where ``x(s) = u``, ``x``/``y`` the cubic Beziers through
    ``0, x1, x2, 1`` and ``0, y1, y2, 1``, and the value ``v0 + mix * dv``.
    That is the Bezier in (time, value) through ``(t0, v0)``,
    ``(t0 + x1 D, v0 + y1 dv)``, ``(t0 + x2 D, v0 + y2 dv)``, ``(t1, v1)``, so
    the key's out tangent has weight ``x1`` and slope ``y1 dv / (x1 D)``, the
    next key's in tangent weight ``1 - x2`` and slope ``(1 - y2) dv / ((1 - x2) D)``.
    With ``0 <= x1, x2 <= 1`` (always, in the shared files) ``x(s)`` never
    folds back, so :meth:`curves.model.Curve.evaluate` is Flare's curve to
    rounding (2e-13 of the value change).  A handle with no time length
    (``x1 = 0`` or ``x2 = 1``: an infinite slope) gets weight 1e-9 with the same
    value offset, as the Lottie reader does: within 1e-8 of the value change.
    ``x1 == y1`` and ``x2 == y2`` is linear, as in the runtime; hold is
    ``constant``, linear ``linear``.

Guarantees
    Teddy and Filip load with their face channels and key counts
    (``tests/test_formats_flare.py``, ``test_teddy_face_channels_and_key_counts``,
    ``test_filip_face_channels``); every hold, linear and cubic segment of
    every shared file evaluates as a direct solve of Flare's ease
    (``test_cubic_eases_evaluate_as_flare``), the tangents are the formulas
    above (``test_easing_mapping_is_exact``) and holds stay constant
    (``test_hold_keys_stay_constant``).  A truncated file, an unknown version,
    nothing keyed, a missing animation or JSON raise one
    :class:`~common.errors.ToonfaceError` naming the file
    (``test_errors_name_the_file``, ``test_missing_animation_and_file``), and
    damaged bytes raise nothing else (``test_fuzzed_flare_raises_only_toonface_error``).
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from typing import Any

from common.errors import ToonfaceError
from curves.formats._files import read_input_bytes
from curves.model import Curve, Key, Take

__all__ = ["CREDIT", "MAX_VERSION", "UnkeyedAnimation", "read_flare"]

CREDIT = (
    "Flare character files from 2d-inc/Flare-Flutter and 2d-inc/developer_quest, MIT, "
    "(c) 2018 2D, Inc.; Teddy by JCToon"
)
MAX_VERSION = 24  # the newest version the Flare-Flutter runtime reads
MIN_WEIGHT = 1e-9
ARTBOARDS, ARTBOARD, COMPONENTS, ANIMATIONS, ANIMATION = 115, 114, 1, 8, 7
# Flare property type -> name (Flare-Flutter's propertyTypesMap)
NUMERIC = {1: "posX", 2: "posY", 3: "scaleX", 4: "scaleY", 5: "rotation", 6: "opacity", 8: "length",
           10: "strength", 13: "floatValue", 17: "sequence", 26: "strokeWidth", 27: "strokeOpacity",
           28: "fillOpacity", 29: "width", 30: "height", 31: "cornerRadius", 32: "innerRadius",
           33: "strokeStart", 34: "strokeEnd", 35: "strokeOffset", 37: "offsetX", 38: "offsetY",
           39: "blurX", 40: "blurY"}  # fmt: skip
INTEGER = {12: "intValue"}
HELD = {18: ("activeChild", "<f"), 15: ("boolValue", "B"), 16: ("isCollisionEnabled", "B")}
OTHER = {7: "drawOrder", 9: "vertices", 11: "trigger", 14: "stringValue", 19: "pathVertices",
         20: "fillColor", 21: "fillGradient", 22: "fillRadial", 23: "strokeColor", 24: "strokeGradient",
         25: "strokeRadial", 36: "color"}  # fmt: skip
INTERP = {0: "constant", 1: "linear", 2: "bezier"}


class UnkeyedAnimation(ToonfaceError):
    """An animation that keys no scalar property (only colors, vertices, draw order, ...)."""


class _Cursor:
    """Bounds-checked reads in one block: past the file's end is truncated, past a block's damaged."""

    def __init__(self, buf: bytes, pos: int, end: int, path: Path, where: str) -> None:
        self.buf, self.start, self.pos, self.end, self.path, self.where = buf, pos, pos, end, path, where

    def fresh(self) -> _Cursor:
        """A new cursor over the same block, from its start."""
        return _Cursor(self.buf, self.start, self.end, self.path, self.where)

    def need(self, n: int, what: str) -> int:
        if self.pos + n > self.end:
            at_end = self.end == len(self.buf)
            raise ToonfaceError(
                f"{'truncated' if at_end else 'damaged'}: {self.where}: {what} needs {n} bytes at "
                f"offset {self.pos}, {'the file' if at_end else 'its block'} ends at {self.end}",
                path=self.path,
            )
        p = self.pos
        self.pos += n
        return p

    def num(self, fmt: str, what: str) -> Any:
        return struct.unpack_from(fmt, self.buf, self.need(struct.calcsize(fmt), what))[0]

    def string(self, what: str) -> str:
        n = self.num("<I", f"{what} length")
        p = self.need(n, what)
        return self.buf[p : p + n].decode("utf-8", errors="replace")

    def eof(self) -> bool:
        return self.pos >= self.end

    def block(self, where: str) -> tuple[int, _Cursor]:
        kind = self.num("B", f"{where} block type")
        n = self.num("<I", f"{where} block length")
        p = self.need(n, f"{where} block (type {kind}) contents")
        return kind, _Cursor(self.buf, p, p + n, self.path, where)


def _component_names(comps: _Cursor) -> list[str]:
    """Names by component index (0: the artboard root), from each component block's first string."""
    names = ["root"]
    for i in range(comps.num("<H", "component count")):
        if comps.eof():
            break
        _, blk = comps.block(f"component {i + 1}")
        try:
            names.append(blk.string("name") or f"component{i + 1}")
        except ToonfaceError:
            names.append(f"component{i + 1}")  # a component the runtime cannot read either
    return names


def _artboards(top: _Cursor) -> list[tuple[str, _Cursor | None, list[_Cursor]]]:
    """(name, components block, animation blocks) of each artboard."""

    def contents(cur: _Cursor, name: str) -> tuple[str, _Cursor | None, list[_Cursor]]:
        comps, anims = None, []
        while not cur.eof():
            kind, blk = cur.block(f"artboard {name!r}")
            if kind == COMPONENTS:
                comps = blk
            elif kind == ANIMATIONS:
                blk.num("<H", "animation count")
                while not blk.eof():
                    akind, ablk = blk.block("animation")
                    if akind == ANIMATION:
                        anims.append(ablk)
        return name, comps, anims

    boards = []
    legacy = _Cursor(top.buf, top.pos, top.end, top.path, "top level")
    while not top.eof():
        kind, blk = top.block("top level")
        if kind == ARTBOARDS:
            blk.num("<H", "artboard count")
            while not blk.eof():
                bkind, board = blk.block("artboards")
                if bkind == ARTBOARD:
                    name = board.string("artboard name")
                    board.need(41, "artboard header")
                    boards.append(contents(board, name))
    if not boards:  # before artboards: components and animations at the top level
        boards.append(contents(legacy, ""))
    return boards


def _curve_keys(
    frames: list[float], values: list[float], interps: list[int], cubics: list[Any], stats: dict
) -> list[Key]:
    """Keys with the tangents of the module docstring's Easing section."""
    n = len(frames)
    # per key: [interp, in_slope, out_slope, in_w, out_w, tangent_type]
    spec: list[list[Any]] = [["linear", 0.0, 0.0, 1 / 3, 1 / 3, "free"] for _ in range(n)]
    for j in range(n):
        kind = interps[j]
        if kind not in INTERP:
            stats["unknown_interpolators"] += 1  # the runtime reads these as linear
            kind = 1
        cub = cubics[j]
        if kind == 2 and cub[0] == cub[1] and cub[2] == cub[3]:
            kind = 1  # the runtime's LinearCubicEase
        spec[j][0] = INTERP[kind]
        if j == n - 1:
            spec[j][5] = ("step", "linear", "free")[kind]
            break
        dt, dv = frames[j + 1] - frames[j], values[j + 1] - values[j]
        if kind == 0:
            spec[j][5] = "step"
        elif kind == 1:
            spec[j][5] = "linear"
            spec[j][2] = spec[j + 1][1] = dv / dt
        else:
            x1, y1, x2, y2 = cub
            if not (0.0 <= x1 <= 1.0 and 0.0 <= x2 <= 1.0):
                stats["clamped_handles"] += 1
            x1, x2 = min(max(x1, 0.0), 1.0), min(max(x2, 0.0), 1.0)
            wo, wi = max(x1, MIN_WEIGHT), max(1.0 - x2, MIN_WEIGHT)
            spec[j][4], spec[j][2] = wo, y1 * dv / wo / dt
            spec[j + 1][3], spec[j + 1][1] = wi, (1.0 - y2) * dv / wi / dt
    return [Key(frames[j], values[j], s[0], s[1], s[2], s[3], s[4], s[5]) for j, s in enumerate(spec)]


def _property(blk: _Cursor, kind: int, label: str, fps: float, stats: dict) -> Curve:
    frames: list[float] = []
    values: list[float] = []
    interps: list[int] = []
    cubics: list[Any] = []
    for j in range(blk.num("<H", "key count")):
        blk.where = f"{label} key {j}"
        seconds = blk.num("<d", "time")
        interp, cubic = 0, (0.0, 0.0, 0.0, 0.0)
        if kind in HELD:
            value = float(blk.num(HELD[kind][1], "value"))
            value = float(math.trunc(value)) if kind == 18 and math.isfinite(value) else value
        else:
            interp = blk.num("B", "interpolator")
            if interp == 2:
                cubic = tuple(float(blk.num("<f", f"cubic {c}")) for c in ("x1", "y1", "x2", "y2"))
            value = float(blk.num("<i" if kind in INTEGER else "<f", "value"))
            if math.isnan(value):
                stats["nan_values"] += 1
                value = 1.0  # as the runtime does
        frame = seconds * fps
        snapped = round(frame) if math.isfinite(frame) else frame
        frames.append(float(snapped) if abs(frame - snapped) < 1e-6 else frame)
        values.append(value)
        interps.append(interp)
        cubics.append(cubic)
    for j in range(len(frames) - 1, 0, -1):
        if abs(frames[j] - frames[j - 1]) < 1e-6 and values[j] == values[j - 1]:
            # Teddy repeats keys 2e-16 s apart: the later key leaves, the earlier one is dropped
            for seq in (frames, values, interps, cubics):
                del seq[j - 1]
            stats["duplicate_keys_merged"] += 1
        elif not frames[j] > frames[j - 1]:
            raise ToonfaceError(
                f"{label} key {j}: time {frames[j] / fps:g} s does not come after {frames[j - 1] / fps:g} s"
                + (
                    " (a jump between two values at one time)"
                    if abs(frames[j] - frames[j - 1]) < 1e-6
                    else ""
                ),
                path=blk.path,
            )
    try:
        return Curve(label, _curve_keys(frames, values, interps, cubics, stats))
    except ToonfaceError as exc:
        raise ToonfaceError(str(exc), path=blk.path) from None


def _keyed(anim: _Cursor, ncomp: int, where: str) -> list[tuple[int, int, _Cursor]]:
    """(component index, property type, property block) of every keyed property."""
    out = []
    for i in range(anim.num("<H", "keyed component count")):
        comp = anim.num("<H", f"keyed component {i} index")
        if comp >= ncomp:
            raise ToonfaceError(
                f"{where}: keyed component {i} refers to component {comp}, the artboard has {ncomp - 1}",
                path=anim.path,
            )
        for p in range(anim.num("<H", f"keyed component {i} property count")):
            kind, blk = anim.block(f"{where} component {comp} property {p}")
            out.append((comp, kind, blk))
    return out


def read_flare(path: str | Path, animation: int | str | None = None, credit: str | None = CREDIT) -> Take:
    """Read one animation of a binary Flare ``.flr`` file.

    Parameters
    ----------
    path : str or Path
    animation : int or str, optional
        Index or name of the animation (default: the first), over all artboards.
    credit : str, optional
        ``meta["credit"]``; defaults to the shared Flare files' credit line.

    Raises
    ------
    ToonfaceError
        Naming the file and what is wrong (see the module docstring).
    """
    path = Path(path)
    buf = read_input_bytes(path)
    if buf[:5] != b"FLARE":
        if buf.lstrip()[:1] in (b"{", b"["):
            try:
                doc = json.loads(buf)
            except (ValueError, UnicodeDecodeError):
                doc = None
            if isinstance(doc, dict) and "version" in doc and ("artboards" in doc or "nodes" in doc):
                raise ToonfaceError("Flare JSON export: only binary .flr files are read", path=path)
            raise ToonfaceError("JSON that is not a Flare document (no FLARE header)", path=path)
        raise ToonfaceError(f"not a Flare file: starts with {buf[:5]!r}, not b'FLARE'", path=path)
    top = _Cursor(buf, 5, len(buf), path, "header")
    version = top.num("<I", "version")
    if not 1 <= version <= MAX_VERSION:
        raise ToonfaceError(f"unknown Flare version {version} (reads 1 to {MAX_VERSION})", path=path)
    if top.eof():
        raise ToonfaceError(f"truncated: the file ends after the header (version {version})", path=path)
    boards = _artboards(top)
    entries = [(b, a) for b in boards for a in b[2]]
    if not entries:
        raise ToonfaceError("has no animations", path=path)
    names = [a.fresh().string("animation name") for _, a in entries]
    if animation is None:
        ai = 0
    elif isinstance(animation, int) and not isinstance(animation, bool):
        ai = animation
    else:
        ai = names.index(animation) if animation in names else -1
    if not 0 <= ai < len(entries):
        raise ToonfaceError(f"no animation {animation!r}; it has {', '.join(map(repr, names))}", path=path)
    (board_name, comps, _), anim = entries[ai]
    comp_names = _component_names(comps) if comps is not None else ["root"]
    name = anim.string("animation name")
    where = f"animation {name!r}"
    anim.where = where
    fps = float(anim.num("B", "fps"))
    duration = float(anim.num("<f", "duration"))
    looping = anim.num("B", "loop flag") == 1
    if fps <= 0:
        raise ToonfaceError(f"{where} has fps 0", path=path)
    # labels over all of the artboard's animations, so a node is named alike in each:
    # the first keyed component of a name keeps it, later ones (in index order) add #index
    keyed_all = set().union(*(_keyed_ids(a, len(comp_names)) for b, a in entries if b is entries[ai][0]))
    node_label: dict[int, str] = {}
    for c in sorted(keyed_all):
        taken = comp_names[c] in node_label.values()
        node_label[c] = f"{comp_names[c]}#{c}" if taken else comp_names[c]
    stats: dict[str, Any] = dict.fromkeys(
        ("nan_values", "clamped_handles", "unknown_interpolators", "duplicate_keys_merged"), 0
    )
    stats["skipped"] = {}
    curves: dict[str, Curve] = {}
    components: dict[str, int] = {}  # label -> component index in the file
    for comp, kind, blk in _keyed(anim, len(comp_names), where):
        node = node_label[comp]
        prop = NUMERIC.get(kind) or INTEGER.get(kind) or (HELD[kind][0] if kind in HELD else None)
        if prop is None:
            skipped = OTHER.get(kind, f"type{kind}")
            stats["skipped"][skipped] = stats["skipped"].get(skipped, 0) + 1
            continue
        label = f"{node}.{prop}"
        if label in curves:
            raise ToonfaceError(f"{where}: channel {label!r} is keyed twice", path=path)
        curve = _property(blk, kind, label, fps, stats)
        if curve.keys:
            curves[label] = curve
            components[label] = comp
    if not curves:
        what = f" (only {', '.join(sorted(stats['skipped']))})" if stats["skipped"] else ""
        raise UnkeyedAnimation(f"{where} keys no scalar property{what}", path=path)
    meta: dict[str, Any] = {
        "source": str(path),
        "file": path.name,
        "format": "flare",
        "fps": fps,
        "version": version,
        "artboard": board_name,
        "animation": name,
        "animations": names,
        "duration_s": duration,
        "loop": looping,
        "flare": {**stats, "components": components, "nodes": comp_names[1:]},
    }
    if credit:
        meta["credit"] = credit
    return Take(curves, fps=fps, rig="flare", meta=meta)


def _keyed_ids(anim: _Cursor, ncomp: int) -> set[int]:
    """Component indices an animation keys (reading a copy of its cursor)."""
    cur = anim.fresh()
    name = cur.string("animation name")
    cur.need(6, "animation header")
    return {c for c, _, _ in _keyed(cur, ncomp, f"animation {name!r}")}
