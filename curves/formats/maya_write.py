"""Writing Maya ``.anim`` ASCII (animImportExport 1.1).

The file layout is described in :mod:`curves.formats.maya`, the angle/weight
convention and the tangent types in :mod:`curves.formats.maya_keys`; this is
their inverse: a written take reads back with the same keys and tangents
(``tests/test_formats_maya.py``, ``test_round_trip_keeps_keys_and_tangents``,
``test_static_attributes_and_multiple_nodes``,
``test_fbx_rotation_converts_as_an_angular_maya_curve``).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

from common.atomic import atomic_write
from common.errors import ToonfaceError
from curves.formats.maya import ANGULAR_UNITS_RAD, CHANNEL_COMMENT, LINEAR_UNITS_CM, TIME_UNITS
from curves.model import NONWEIGHTED, Take

__all__ = ["write_anim"]


def _unit_name(fps: float) -> str:
    for name, rate in TIME_UNITS.items():
        if rate == fps:
            return name
    return f"{fps:g}fps"


def _output_of(name: str) -> str:
    """Maya's output type for a channel named like a Maya transform attribute (FBX/.anim names)."""
    leaf = name.rsplit(".", 1)[-1]
    if re.fullmatch(r"rotate[XYZ]?", leaf):
        return "angular"
    if re.fullmatch(r"translate[XYZ]?", leaf):
        return "linear"
    return "unitless"


def _maya_name(name: str) -> str:
    """A valid Maya attribute/node name: letters, digits, underscores, not starting with a digit."""
    clean = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return f"_{clean}" if clean[:1].isdigit() else clean


def _fmt(x: float) -> str:
    return repr(float(x))


def _angle_weight(
    slope: float, weight: float, d: float, fps: float, scale: float, angle_unit: float
) -> tuple[str, str]:
    """Maya's (angle, weight) of a toonface tangent; the inverse of the reader's mapping."""
    ang = math.atan(slope * scale * fps)
    w = 3.0 * weight * d / fps / math.cos(ang)
    return _fmt(ang / angle_unit), _fmt(w)


def write_anim(take: Take, path: str | Path) -> Path:
    """Write ``take`` as a Maya ``.anim`` file (atomically).

    Bezier tangents are written ``fixed`` with their exact angle and weight;
    a curve is ``weighted 1`` unless every tangent weight is 1/3.  Linear
    segments get ``linear`` tangents on both sides, constant ones a ``step``
    out tangent.  Units, node and attribute names come from
    ``take.meta["maya"]`` when the take was read from an .anim file;
    otherwise channels are attributes of a node named by the rig, unitless
    unless named like Maya's ``rotateX`` (angular) or ``translateX`` (linear).
    Each block is preceded by a comment with the channel's own name, which
    the reader restores (Maya ignores it); the attribute name itself is made
    valid for Maya (letters, digits, underscores).
    """
    path = Path(path)
    maya = take.meta.get("maya", {}) if isinstance(take.meta.get("maya"), dict) else {}
    units = maya.get("units", {})
    lin, ang = units.get("linear", "cm"), units.get("angular", "deg")
    if lin not in LINEAR_UNITS_CM or ang not in ANGULAR_UNITS_RAD:
        raise ToonfaceError(f"cannot write units {lin}/{ang}", path=path)
    chans = maya.get("channels", {})
    fps = float(take.fps)
    out = [
        "animVersion 1.1;",
        "mayaVersion 2024;",
        f"timeUnit {_unit_name(fps)};",
        f"linearUnit {lin};",
        f"angularUnit {ang};",
        f"startTime {_fmt(take.start)};",
        f"endTime {_fmt(take.end)};",
    ]
    used: set[tuple[str, str]] = set()
    for idx, (name, curve) in enumerate(take.curves.items()):
        if not curve.keys:
            continue
        info = chans.get(name, {})
        node = info.get("node") or _maya_name(take.rig) or "toonface"
        output = info.get("output") or _output_of(name)
        scale = {"linear": LINEAR_UNITS_CM[lin], "angular": ANGULAR_UNITS_RAD[ang]}.get(output, 1.0)
        leaf = info.get("leaf") or _maya_name(name)
        attr = info.get("attr") or leaf
        plug = re.fullmatch(r"(.+)\.((translate|rotate|scale)[XYZ])", name)
        if plug and not info:  # "pCube1.rotateY" (FBX names): Maya's own node and plug
            node, leaf, attr = _maya_name(plug[1]), plug[2], f"{plug[3]}.{plug[2]}"
        while (node, attr) in used:
            leaf = attr = f"{attr}_"
        used.add((node, attr))
        out.append(CHANNEL_COMMENT + json.dumps(name))
        keys = curve.keys
        weighted = any(k.in_weight != NONWEIGHTED or k.out_weight != NONWEIGHTED for k in keys)
        out += [
            f"anim {attr} {leaf} {node} 0 0 {idx};",
            "animData {",
            "  input time;",
            f"  output {output};",
            f"  weighted {int(weighted)};",
            "  preInfinity constant;",
            "  postInfinity constant;",
            "  keys {",
        ]
        t = curve.times
        n = len(keys)
        for i, k in enumerate(keys):
            d_prev = t[i] - t[i - 1] if i > 0 else (t[1] - t[0] if n > 1 else 1.0)
            d_next = t[i + 1] - t[i] if i < n - 1 else (t[-1] - t[-2] if n > 1 else 1.0)
            prev_interp = keys[i - 1].interpolation if i > 0 else None
            itype = "linear" if prev_interp == "linear" else "fixed"
            otype = {"linear": "linear", "constant": "step"}.get(k.interpolation, "fixed")
            if otype == "linear" and i == n - 1:
                otype = "fixed"
            fields = [_fmt(k.time), _fmt(k.value), itype, otype]
            lock = int(itype == otype == "fixed" and k.in_slope == k.out_slope)
            wlock = int(k.in_weight == k.out_weight)
            fields += [str(lock), str(wlock), str(int(k.breakdown))]
            aunit = ANGULAR_UNITS_RAD[ang]
            if itype == "fixed":
                fields += _angle_weight(k.in_slope, k.in_weight, d_prev, fps, scale, aunit)
            if otype == "fixed":
                fields += _angle_weight(k.out_slope, k.out_weight, d_next, fps, scale, aunit)
            out.append("    " + " ".join(fields) + ";")
        out += ["  }", "}"]
    with atomic_write(path) as fh:
        fh.write("\n".join(out) + "\n")
    return path
