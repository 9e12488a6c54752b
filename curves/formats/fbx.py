"""FBX ASCII animation curves (read), as Maya's FBX exporter writes them (FBX 7.x).

What is read
    Every ``AnimationCurve`` connected (through an ``AnimationCurveNode``) to
    a model's ``Lcl Translation``/``Lcl Rotation``/``Lcl Scaling`` or to a
    blend-shape channel's ``DeformPercent``.  Channels are named as Maya
    names the attributes: ``pCube1.translateX``, ``pCube1.rotateY`` (Euler
    degrees), ``pCube1.scaleZ``, and a blend-shape channel by its own name
    (``Squish.TopH``, values in percent).  Other properties are named
    ``<object>.<property>.<component>``.

Keys
    ``KeyTime`` is in FBX ticks (46186158000 per second); key times become
    frames at the scene's ``TimeMode`` rate.  ``KeyAttrFlags`` /
    ``KeyAttrDataFloat`` / ``KeyAttrRefCount`` give, run-length encoded, each
    key's interpolation (constant, linear, cubic), tangent mode (auto, user,
    TCB, break, clamp) and its data: the right slope, the next key's left
    slope (value units per second) and both weights (fractions of the
    interval, 16-bit fixed point / 9999), which are toonface's weights
    already.  A non-weighted side has weight 1/3.  Auto tangents store
    their bias instead of a slope; their slope is the FBX SDK's auto
    tangent: Catmull-Rom in time, flat at the first and last key and, when
    clamped, flat at a key not strictly between its neighbours (the SDK's
    progressive clamp eases into that; toonface makes it a hard clamp).  ``ConstantNext`` (hold
    the next value) is read as constant and counted in
    ``take.meta["fbx"]["approximated"]``.

Guarantees
    The ufbx Maya scenes read as the FBX SDK's own comment lines say
    (``tests/test_formats_fbx.py``, ``test_ufbx_scene_matches_the_sdk_comments``),
    clamped auto tangents are flat at holds and extremes
    (``test_clamped_auto_tangents_are_flat_at_holds_and_extremes``), and a bad
    or damaged file raises only :class:`~common.errors.ToonfaceError` naming what
    is wrong (``test_bad_fbx_names_what_is_wrong``, ``test_fuzzed_file_raises_only_toonface_error``).
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from common.errors import ToonfaceError
from curves.formats._files import read_input_bytes
from curves.model import NONWEIGHTED, Curve, Key, Take

__all__ = ["KTIME_PER_SECOND", "TIME_MODES", "read_fbx"]

KTIME_PER_SECOND = 46186158000
# FbxTime::EMode
TIME_MODES = {0: 30.0, 1: 120.0, 2: 100.0, 3: 60.0, 4: 50.0, 5: 48.0, 6: 30.0, 7: 30.0, 8: 30000 / 1001,
              9: 30000 / 1001, 10: 25.0, 11: 24.0, 12: 1000.0, 13: 24000 / 1001, 15: 96.0, 16: 72.0,
              17: 60000 / 1001, 18: 120000 / 1001}  # fmt: skip
# FbxAnimCurveDef flags
CONSTANT, LINEAR, CUBIC = 0x2, 0x4, 0x8
TANGENT_AUTO, TANGENT_TCB, TANGENT_USER, TANGENT_BREAK = 0x100, 0x200, 0x400, 0x800
CLAMP, CLAMP_PROGRESSIVE = 0x1000, 0x4000
CONSTANT_NEXT = 0x100
WEIGHTED_RIGHT, WEIGHTED_NEXT_LEFT = 0x1000000, 0x2000000
MAYA_ATTR = {"Lcl Translation": "translate", "Lcl Rotation": "rotate", "Lcl Scaling": "scale"}

_TOKEN = re.compile(
    r'\s*(?:(;[^\n]*)|("(?:[^"\\]|\\.)*")|([A-Za-z_][\w|]*)\s*:(?!:)|(\{)|(\})|(,)|(\*\d+)'
    r"|([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)|([A-Za-z_][\w|.]*))"
)


@dataclass
class _Node:
    name: str
    values: list[Any] = field(default_factory=list)
    children: list[_Node] = field(default_factory=list)

    def child(self, name: str) -> _Node | None:
        return next((c for c in self.children if c.name == name), None)

    def array(self, name: str) -> list[Any]:
        c = self.child(name)
        if c is None:
            return []
        a = c.child("a")
        return a.values if a is not None else c.values


def _tokens(text: str, path: Path) -> list[tuple[str, Any, int]]:
    out = []
    pos = 0
    n = len(text)
    while pos < n:
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            if text[pos:].strip() == "":
                break
            line = text.count("\n", 0, pos) + 1
            raise ToonfaceError(f"line {line}: cannot read {text[pos : pos + 20].strip()!r}", path=path)
        pos = m.end()
        line = 0  # computed lazily for errors only
        if m.group(1) is not None:
            continue
        if m.group(2) is not None:
            out.append(("str", m.group(2)[1:-1], m.start(2)))
        elif m.group(3) is not None:
            out.append(("key", m.group(3), m.start(3)))
        elif m.group(4):
            out.append(("{", None, m.start(4)))
        elif m.group(5):
            out.append(("}", None, m.start(5)))
        elif m.group(6):
            out.append((",", None, m.start(6)))
        elif m.group(7):
            out.append(("count", int(m.group(7)[1:]), m.start(7)))
        elif m.group(8) is not None:
            s = m.group(8)
            out.append(("num", float(s) if any(c in s for c in ".eE") else int(s), m.start(8)))
        else:
            out.append(("word", m.group(9), m.start(9)))
        del line
    return out


def _parse(text: str, path: Path) -> _Node:
    toks = _tokens(text, path)
    i = 0

    def where(k: int) -> str:
        pos = toks[k][2] if k < len(toks) else len(text)
        return f"line {text.count(chr(10), 0, pos) + 1}"

    def node(depth: int) -> _Node:
        nonlocal i
        if depth > 64:
            raise ToonfaceError(f"{where(i)}: nested too deeply", path=path)
        kind, name, _ = toks[i]
        i += 1
        nd = _Node(name)
        expect_value = True
        while i < len(toks):
            kind, val, _ = toks[i]
            if kind in ("str", "num", "word", "count") and expect_value:
                nd.values.append(val)
                i += 1
                expect_value = False
            elif kind == ",":
                i += 1
                expect_value = True
            elif kind == "{":
                i += 1
                while True:
                    if i >= len(toks):
                        raise ToonfaceError(f"file ends inside {name!r} (truncated?)", path=path)
                    if toks[i][0] == "}":
                        i += 1
                        break
                    if toks[i][0] != "key":
                        raise ToonfaceError(f"{where(i)}: expected a property name in {name!r}", path=path)
                    nd.children.append(node(depth + 1))
                return nd
            else:
                return nd
        return nd

    root = _Node("root")
    while i < len(toks):
        if toks[i][0] != "key":
            raise ToonfaceError(f"{where(i)}: expected a property name at the top level", path=path)
        root.children.append(node(0))
    return root


def _float32(bits: Any) -> float:
    return struct.unpack("<f", struct.pack("<i", int(bits)))[0]


def _fps(root: _Node, path: Path) -> float:
    gs = root.child("GlobalSettings")
    mode, custom = 11, -1.0
    props = gs.child("Properties70") if gs else None
    for p in props.children if props else []:
        if p.name == "P" and p.values[:1] == ["TimeMode"]:
            mode = int(p.values[-1])
        if p.name == "P" and p.values[:1] == ["CustomFrameRate"]:
            custom = float(p.values[-1])
    if mode == 14:
        if custom <= 0:
            raise ToonfaceError("TimeMode is custom but CustomFrameRate is not positive", path=path)
        return custom
    if mode not in TIME_MODES:
        raise ToonfaceError(f"unknown TimeMode {mode}", path=path)
    return TIME_MODES[mode]


def _curve_keys(obj: _Node, name: str, fps: float, path: Path, approx: list[str]) -> list[Key]:
    times = obj.array("KeyTime")
    values = obj.array("KeyValueFloat") or obj.array("KeyValueDouble")
    flags = obj.array("KeyAttrFlags")
    data = obj.array("KeyAttrDataFloat")
    refs = obj.array("KeyAttrRefCount")
    n = len(times)
    where = f"channel {name!r}"
    if len(values) != n:
        raise ToonfaceError(f"{where}: {n} key times but {len(values)} values", path=path)
    if len(data) != 4 * len(flags) or len(refs) != len(flags) or sum(int(r) for r in refs) != n:
        raise ToonfaceError(
            f"{where}: key attributes do not cover the {n} keys (flags {len(flags)}, data {len(data)}, "
            f"refcounts sum {sum(int(r) for r in refs)})",
            path=path,
        )
    per_key: list[tuple[int, list[Any]]] = []
    for f, r, j in zip(flags, refs, range(len(flags)), strict=True):
        per_key += [(int(f), data[4 * j : 4 * j + 4])] * int(r)
    frames = []
    for k, t in enumerate(times):
        if not isinstance(t, int):
            raise ToonfaceError(f"{where} key {k}: KeyTime {t!r} is not an integer tick count", path=path)
        f = t / KTIME_PER_SECOND * fps
        frames.append(float(round(f)) if abs(f - round(f)) < 1e-6 else f)
    for k in range(1, n):
        if not frames[k] > frames[k - 1]:
            raise ToonfaceError(f"{where} key {k}: time does not come after key {k - 1}", path=path)
    kinds, user, clamp, data_f = [], [], [], []
    for k in range(n):
        flag, d = per_key[k]
        kinds.append("constant" if flag & CONSTANT else "linear" if flag & LINEAR else "bezier")
        user.append(bool(flag & TANGENT_USER))
        clamp.append(bool(flag & (CLAMP | CLAMP_PROGRESSIVE)))
        packed = int(d[2]) & 0xFFFFFFFF
        weights = ((packed & 0xFFFF) / 9999.0, (packed >> 16) / 9999.0)
        data_f.append((flag, _float32(d[0]) / fps, _float32(d[1]) / fps, weights))
        if flag & CONSTANT and flag & CONSTANT_NEXT and k < n - 1:
            approx.append(f"{name} key {k}: ConstantNext read as constant")
    try:
        vals = [float(v) for v in values]
    except (TypeError, ValueError):
        raise ToonfaceError(f"{where}: a key value is not a number", path=path) from None

    def auto_slope(i: int) -> float:
        # the FBX SDK's auto tangent: Catmull-Rom in time, flat at the ends and,
        # when clamped, at a key that is not strictly between its neighbours
        if i == 0 or i == n - 1:
            return 0.0
        if clamp[i] and not min(vals[i - 1], vals[i + 1]) < vals[i] < max(vals[i - 1], vals[i + 1]):
            return 0.0
        return (vals[i + 1] - vals[i - 1]) / (frames[i + 1] - frames[i - 1])

    keys = []
    for k in range(n):
        flag, right, _, (w_right, _) = data_f[k]
        kind = kinds[k]
        if kind == "bezier":
            out_slope = right if user[k] else auto_slope(k)
            out_w = w_right if user[k] and flag & WEIGHTED_RIGHT else NONWEIGHTED
            ttype = ("free" if flag & TANGENT_BREAK else "aligned") if user[k] else "auto"
            if not user[k] and clamp[k]:
                ttype = "auto_clamped"
        elif kind == "linear":
            out_slope = (vals[k + 1] - vals[k]) / (frames[k + 1] - frames[k]) if k < n - 1 else 0.0
            out_w, ttype = NONWEIGHTED, "linear"
        else:
            out_slope, out_w, ttype = 0.0, NONWEIGHTED, "step"
        in_slope, in_w = 0.0, NONWEIGHTED
        if k > 0:
            pflag, _, p_next, (_, pw_next) = data_f[k - 1]
            if kinds[k - 1] == "linear":
                in_slope = (vals[k] - vals[k - 1]) / (frames[k] - frames[k - 1])
            elif kinds[k - 1] == "bezier" and user[k - 1]:
                in_slope = p_next  # the previous key stores this key's left slope
                in_w = pw_next if pflag & WEIGHTED_NEXT_LEFT else NONWEIGHTED
            elif kinds[k - 1] == "bezier":
                in_slope = auto_slope(k) if not user[k] else out_slope
        keys.append(Key(frames[k], vals[k], kind, in_slope, out_slope, in_w, out_w, ttype))  # type: ignore[arg-type]
    return keys


def read_fbx(path: str | Path) -> Take:
    """Read the animation curves of an FBX ASCII file.

    Raises
    ------
    ToonfaceError
        For a binary FBX, a malformed or truncated file, or key data that do
        not add up, naming the line or channel.
    """
    path = Path(path)
    raw = read_input_bytes(path)
    if raw.startswith(b"Kaydara FBX Binary"):
        raise ToonfaceError("binary FBX is not supported; export FBX ASCII", path=path)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    root = _parse(text, path)
    objects = root.child("Objects")
    conns = root.child("Connections")
    if objects is None or conns is None:
        raise ToonfaceError("not an FBX scene (no Objects or Connections)", path=path)
    fps = _fps(root, path)
    by_id: dict[int, _Node] = {
        o.values[0]: o for o in objects.children if o.values and isinstance(o.values[0], int)
    }
    links: dict[int, list[tuple[int, str]]] = {}
    for c in conns.children:
        if c.name == "C" and len(c.values) >= 3 and c.values[0] == "OP":
            links.setdefault(c.values[1], []).append(
                (c.values[2], str(c.values[3]) if len(c.values) > 3 else "")
            )

    def label(obj: _Node) -> str:
        name = str(obj.values[1]) if len(obj.values) > 1 else "?"
        return name.split("::", 1)[-1]

    curves: dict[str, Curve] = {}
    approx: list[str] = []
    for oid, obj in by_id.items():
        if obj.name != "AnimationCurve":
            continue
        for node_id, comp in links.get(oid, []):
            for target_id, prop in links.get(node_id, []):
                target = by_id.get(target_id)
                if target is None:
                    continue
                comp_name = comp.split("|", 1)[-1]
                if prop in MAYA_ATTR:
                    name = f"{label(target)}.{MAYA_ATTR[prop]}{comp_name}"
                elif prop == "DeformPercent":
                    name = label(target)
                else:
                    name = f"{label(target)}.{prop}.{comp_name}"
                if name in curves:
                    raise ToonfaceError(f"channel {name!r} is animated twice", path=path)
                try:
                    curves[name] = Curve(name, _curve_keys(obj, name, fps, path, approx))
                except ToonfaceError as exc:
                    raise ToonfaceError(str(exc).removeprefix(f"{path}: "), path=path) from None
    if not curves:
        raise ToonfaceError("has no animation curves connected to a model or blend shape", path=path)
    meta = {"source": str(path), "format": "fbx-ascii", "fbx": {"approximated": approx}}
    return Take(curves, fps=fps, rig="fbx", meta=meta)
