"""Coupled channels share key times (the paper's cure for "uncoordinated movements").

The paper processes every curve independently and names unsynchronized
facial features (e.g. one brow moving without the other) as an artifact;
keying coupled channels together is the cure it suggests.  A coupled group
is stylized channel by channel as usual; then every other channel of the
group is re-keyed at the *leader's* key times (the first channel named):
its value and slope there are read from its own stylized curve, so it keeps
its shape while the group moves on the same keys.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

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
    """Re-key every follower of each group at its leader's key times."""
    out = dict(curves)
    for g in groups:
        times = curves[g[0]].times
        for c in g[1:]:
            out[c] = rekey(curves[c], times)
    return out
