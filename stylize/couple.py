"""Coupled channels share key times (the paper's cure for "uncoordinated movements").

The paper processes every curve independently and names unsynchronized
facial features (e.g. one brow moving without the other) as an artifact;
keying coupled channels together is the cure it suggests.  A coupled group
is stylized channel by channel as usual; then every other channel of the
group is re-keyed at the *leader's* key times (the first channel named):
its value and slope there are read from its own stylized curve, so it keeps
its shape while the group moves on the same keys.  Left/right pairs
(:func:`auto_groups`) can instead follow their first side plus the
performer's own left/right difference (:func:`follow_pairs`), which keeps the
output's asymmetry the performer's (``tests/test_stylize.py``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from common.errors import ToonfaceError
from curves.model import NONWEIGHTED, Curve, Key

AUTO = "auto"


def auto_groups(channels: Iterable[str]) -> list[tuple[str, ...]]:
    """Left/right pairs present in ``channels`` (``xLeft``/``xRight``, ``leftEyeX``/``rightEyeX``)."""
    names = set(channels)
    out = []
    for c in sorted(names):
        if c.endswith("Left") and c[:-4] + "Right" in names:
            out.append((c, c[:-4] + "Right"))
        elif c.startswith("leftEye") and "rightEye" + c[7:] in names:
            out.append((c, "rightEye" + c[7:]))
    return out


def parse_groups(specs: Sequence[str], channels: Iterable[str]) -> list[tuple[str, ...]]:
    """``["auto"]`` or ``["browDownLeft,browDownRight", ...]`` -> validated groups."""
    names = list(channels)
    groups: list[tuple[str, ...]] = []
    for spec in specs:
        if spec.strip() == AUTO:
            groups.extend(auto_groups(names))
            continue
        g = tuple(x.strip() for x in spec.split(",") if x.strip())
        if len(g) < 2:
            raise ToonfaceError(f"--couple {spec!r}: name at least two channels, comma separated")
        missing = [c for c in g if c not in names]
        if missing:
            raise ToonfaceError(f"--couple {spec!r}: the take has no channel {missing[0]!r}")
        groups.append(g)
    seen: set[str] = set()
    for g in groups:
        dup = seen.intersection(g)
        if dup:
            raise ToonfaceError(f"--couple: channel {sorted(dup)[0]!r} is in more than one group")
        seen.update(g)
    return groups


def rekey(curve: Curve, times: np.ndarray) -> Curve:
    """``curve`` re-keyed at ``times``: values and (central-difference) slopes from the curve."""
    h = 0.25
    v = curve.evaluate(times)
    s = (curve.evaluate(times + h) - curve.evaluate(times - h)) / (2 * h)
    keys = [
        Key(float(t), float(vi), "bezier", float(si), float(si), NONWEIGHTED, NONWEIGHTED, "aligned")
        for t, vi, si in zip(times, v, s, strict=True)
    ]
    return Curve(curve.name, keys)


def couple(curves: Mapping[str, Curve], groups: Sequence[tuple[str, ...]]) -> dict[str, Curve]:
    """Re-key every follower of each group at its leader's key times (one keyed there already stays)."""
    out = dict(curves)
    for g in groups:
        times = curves[g[0]].times
        for c in g[1:]:
            if not np.array_equal(curves[c].times, times):
                out[c] = rekey(curves[c], times)
    return out


def follow_pairs(
    curves: Mapping[str, Curve], mocap: Mapping[str, Curve], pairs: Sequence[tuple[str, str]]
) -> dict[str, Curve]:
    """Each pair's second side keyed as its first plus the performer's left/right difference.

    ``b = a + d``, with ``d`` the mocap's ``b - a`` (smoothed over about two
    frames) at ``a``'s key times: both sides share key times and eases, and
    they differ where and as much as the performer's sides did, so the
    output's asymmetry stays the mocap's own.  A flat key of ``a`` stays flat
    on ``b`` (an extreme keyed flat on both sides).
    """
    from scipy.ndimage import gaussian_filter1d

    out = dict(curves)
    for a, b in pairs:
        lead, ma, mb = curves[a], mocap[a], mocap[b]
        if len(lead) == 0 or len(ma) < 2 or len(mb) < 2:
            continue
        grid = np.arange(np.floor(min(ma.start, mb.start)), np.ceil(max(ma.end, mb.end)) + 1.0)
        diff = gaussian_filter1d(mb.evaluate(grid) - ma.evaluate(grid), 2.0, mode="nearest")
        slope = np.gradient(diff, grid) if grid.size > 1 else np.zeros_like(diff)
        t = lead.times
        d, ds = np.interp(t, grid, diff), np.interp(t, grid, slope)
        keys = []
        for k, dk, sk in zip(lead.keys, d, ds, strict=True):
            flat = k.in_slope == 0.0 and k.out_slope == 0.0
            ds_k = 0.0 if flat else float(sk)
            keys.append(
                replace(
                    k, value=k.value + float(dk), in_slope=k.in_slope + ds_k, out_slope=k.out_slope + ds_k
                )
            )
        out[b] = Curve(b, keys)
    return out
