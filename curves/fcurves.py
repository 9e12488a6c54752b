"""Keys <-> Blender F-curve arrays (co, handles, interpolation, handle types), exactly, without bpy.

A :class:`~curves.model.Curve` key becomes one Blender keyframe: ``co`` is
(frame, value), the handles are the absolute positions of
:meth:`Curve.handles` (weight = handle time-length as a fraction of the
neighbouring interval), both handle types are ``FREE`` so Blender keeps them
as written, and the interpolation is the key's (CONSTANT/LINEAR/BEZIER).

Handles are written as :meth:`Curve.handles` gives them, also where two
handles overlap in time: :meth:`Curve.evaluate` follows Blender 5's own
evaluation there (each handle clamped alone, first crossing), checked in
``tests/test_render_blender.py`` against ``FCurve.evaluate``.

Blender stores keyframe coordinates as 32-bit floats.  So that a take comes
back from Blender to 1e-9, :func:`curve_record` keeps the float64 keys next to
the action (an ID property) and :func:`curve_from_fcurve` uses a recorded key
wherever Blender's float32 keyframe still equals it; a key an animator moved,
added or retyped is read from the F-curve itself (float32 precision).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from common.errors import ToonfaceError
from curves.model import Curve, Key

#: Blender's enum order for ``Keyframe.interpolation`` (first three items).
BLENDER_INTERPOLATION = ("CONSTANT", "LINEAR", "BEZIER")
#: Blender's enum order for ``Keyframe.handle_left_type``.
BLENDER_HANDLE_TYPES = ("FREE", "ALIGNED", "VECTOR", "AUTO", "AUTO_CLAMPED")

_RECORD_FIELDS = ("time", "value", "in_slope", "out_slope", "in_weight", "out_weight")


def fcurve_arrays(curve: Curve) -> dict[str, NDArray[Any]]:
    """The flat arrays ``keyframe_points.foreach_set`` takes for ``curve``.

    Returns
    -------
    dict
        ``co``, ``handle_left``, ``handle_right`` (float, length 2n),
        ``interpolation`` and ``handle_left_type``/``handle_right_type``
        (int enum indices, length n; handles are FREE).
    """
    n = len(curve)
    left, right = curve.handles()
    co = np.column_stack([curve.times, curve.values])
    interp = np.array([BLENDER_INTERPOLATION.index(k.interpolation.upper()) for k in curve.keys], int)
    free = np.zeros(n, int)
    return {
        "co": co.ravel(),
        "handle_left": left.ravel(),
        "handle_right": right.ravel(),
        "interpolation": interp,
        "handle_left_type": free,
        "handle_right_type": free.copy(),
    }


def curve_record(curve: Curve) -> dict[str, Any]:
    """The float64 keys of ``curve`` as plain lists (stored as an ID property)."""
    rec: dict[str, Any] = {f: [float(getattr(k, f)) for k in curve.keys] for f in _RECORD_FIELDS}
    rec["interpolation"] = "|".join(k.interpolation for k in curve.keys)
    rec["tangent_type"] = "|".join(k.tangent_type for k in curve.keys)
    rec["breakdown"] = [int(k.breakdown) for k in curve.keys]
    return rec


def _f32_signature(co: NDArray, hl: NDArray, hr: NDArray, interp: list[str]) -> list[tuple]:
    c = co.astype(np.float32).reshape(-1, 2)
    a = hl.astype(np.float32).reshape(-1, 2)
    b = hr.astype(np.float32).reshape(-1, 2)
    return [(*c[i], *a[i], *b[i], interp[i]) for i in range(len(c))]


def _keys_from_handles(
    name: str, co: NDArray, hl: NDArray, hr: NDArray, interp: list[str], htypes: list[str]
) -> list[Key]:
    co = co.reshape(-1, 2).astype(float)
    hl = hl.reshape(-1, 2).astype(float)
    hr = hr.reshape(-1, 2).astype(float)
    n = len(co)
    t = co[:, 0]
    dt = np.diff(t)
    keys = []
    for i in range(n):
        d_prev = dt[i - 1] if i > 0 else (dt[0] if n > 1 else 1.0)
        d_next = dt[i] if i < n - 1 else (dt[-1] if n > 1 else 1.0)
        lx = max(t[i] - hl[i, 0], 0.0)
        rx = max(hr[i, 0] - t[i], 0.0)
        in_slope = (co[i, 1] - hl[i, 1]) / lx if lx > 1e-12 else 0.0
        out_slope = (hr[i, 1] - co[i, 1]) / rx if rx > 1e-12 else 0.0
        keys.append(
            Key(
                float(t[i]),
                float(co[i, 1]),
                interp[i].lower(),  # type: ignore[arg-type]
                float(in_slope),
                float(out_slope),
                float(lx / d_prev),
                float(rx / d_next),
                tangent_type=htypes[i].lower(),
            )
        )
    return keys


def curve_from_fcurve(
    name: str,
    co: NDArray,
    handle_left: NDArray,
    handle_right: NDArray,
    interpolation: list[str],
    handle_types: list[str] | None = None,
    record: dict[str, Any] | None = None,
) -> Curve:
    """Rebuild a :class:`Curve` from Blender keyframe arrays.

    Parameters
    ----------
    name : str
        Channel name for the curve.
    co, handle_left, handle_right : array
        Flat float arrays as ``foreach_get`` returns them (length 2n).
    interpolation : list of str
        Blender interpolation names per key.
    handle_types : list of str, optional
        Blender handle type names per key (kept as the key's tangent type).
    record : dict, optional
        The :func:`curve_record` written with the action; keys whose float32
        image is unchanged come back from it exactly.
    """
    n = len(co) // 2
    htypes = list(handle_types or ["FREE"] * n)
    for i, it in enumerate(interpolation):
        if it not in BLENDER_INTERPOLATION:
            raise ToonfaceError(
                f"channel {name!r}: key {i} uses Blender's {it} easing, which a toonface curve "
                "cannot hold; set it to Bezier, Linear or Constant"
            )
    keys = _keys_from_handles(name, co, handle_left, handle_right, interpolation, htypes)
    if record:
        exact = Curve.__new__(Curve)  # the recorded keys, validated below with the result
        exact.name = name
        exact.keys = [
            Key(
                *(float(record[f][j]) for f in _RECORD_FIELDS[:2]),
                record["interpolation"].split("|")[j],  # type: ignore[arg-type]
                *(float(record[f][j]) for f in _RECORD_FIELDS[2:]),
                tangent_type=record["tangent_type"].split("|")[j],
                breakdown=bool(record["breakdown"][j]),
            )
            for j in range(len(record["time"]))
        ]
        e = fcurve_arrays(exact)
        rec_interp = [k.interpolation.upper() for k in exact.keys]
        rec_sig = _f32_signature(e["co"], e["handle_left"], e["handle_right"], rec_interp)
        lookup = {s: j for j, s in enumerate(rec_sig)}
        sig = _f32_signature(np.asarray(co), np.asarray(handle_left), np.asarray(handle_right),
                             list(interpolation))  # fmt: skip
        if n == len(rec_sig):
            # Handles are relative to the neighbours, so a key is exact only if
            # its neighbours are unchanged too: compare position by position.
            keys = [exact.keys[i] if sig[i] == rec_sig[i] else keys[i] for i in range(n)]
        else:
            keys = [exact.keys[lookup[s]] if s in lookup and _same_neighbours(i, lookup[s], sig, rec_sig)
                    else keys[i] for i, s in enumerate(sig)]  # fmt: skip
    return Curve(name, keys)


def _same_neighbours(i: int, j: int, sig: list[tuple], rec_sig: list[tuple]) -> bool:
    def nb(seq: list[tuple], k: int) -> tuple:
        return (seq[k - 1][:2] if k > 0 else None, seq[k + 1][:2] if k + 1 < len(seq) else None)

    return nb(sig, i) == nb(rec_sig, j)
