"""Curves as glTF sampler data: Hermite <-> Bezier, what CUBICSPLINE cannot hold, shared times, grouping.

A glTF CUBICSPLINE sampler is a cubic Hermite spline; toonface's non-weighted
Bezier (weight 1/3) and linear segments are such splines exactly
(:mod:`curves.formats.gltf`).  A *weighted* Bezier segment is not a cubic
in time at all, so no finite number of Hermite pieces is it exactly: it is
followed by Hermite pieces through exact points of the curve (value and
slope) until they stay within ``tolerance`` of it (default ``BAKE_TOL``
value units, times the curve's range where that exceeds 1), which adds at
most about one key per weighted segment at the default, not one per frame.  A step
inside a cubic curve becomes a hold and a ``STEP_RAMP``-frame ramp.

Curves that share a sampler (the morph targets of one mesh, the components of
one node's translation) share its key times; :func:`group_by_times` puts
curves whose key times differ on samplers of their own, so that the keys the
file stores stay near the curves' own.

Guarantees: the Hermite <-> Bezier conversion is exact and the spline
follows the curve to the tolerance (``tests/test_formats_gltf.py``,
``test_hermite_bezier_conversion_is_exact``,
``test_weighted_and_step_segments_are_baked_closely``); a stylized take keeps
its key count within 2x (``tests/test_formats_gltf_keys.py``,
``test_stylized_take_keeps_its_key_count``), and grouping never adds more
than ``GROUP_SLACK`` to what one sampler per curve would store
(``test_grouping_stays_within_its_slack``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from common.errors import ToonfaceError
from curves.model import NONWEIGHTED, Curve, Key

__all__ = [
    "BAKE_TOL",
    "MERGE",
    "group_by_times",
    "hermite_knots",
    "hermite_to_keys",
    "keys_to_hermite",
    "sampler_data",
    "sampler_kind",
]

STEP_RAMP = 0.01  # frames: the ramp that stands in for a step inside a cubic curve
MERGE = 1e-4  # frames: key times closer than this share one glTF key
# value units (times the curve's range above 1): how closely weighted segments are followed; 0.5 % of a
# blendshape's range, 20x inside the stylizer's largest miss (0.1). Stylized takes whose bridges carry
# the library's handle weights are weighted almost everywhere: at 1e-3 the real take's file stored 2.2x
# its keys, at 5e-3 1.6x (tests/test_formats_gltf_blender.py)
BAKE_TOL = 5e-3
GROUP_SLACK = 0.05  # grouping may store this fraction more keys than one sampler per curve would

Knot = tuple[float, float, float, float]  # time (frames), value, in slope, out slope (per frame)
PROBES = np.arange(1, 8) / 8.0  # where a Hermite piece is compared with the curve, as fractions of it
Group = tuple[int, str, list[int], NDArray[np.float64]]  # id, kind, member indices, shared times


def hermite_to_keys(
    times_s: NDArray[np.float64],
    values: NDArray[np.float64],
    in_tangents: NDArray[np.float64],
    out_tangents: NDArray[np.float64],
    fps: float,
) -> list[Key]:
    """glTF CUBICSPLINE keys (seconds, per-second tangents) as toonface Bezier keys.

    Exact: a Hermite segment is the Bezier whose handles sit a third of the
    interval from each key along the tangent, i.e. slope ``tangent / fps``
    per frame and weight 1/3.
    """
    return [
        Key(float(t * fps), float(v), "bezier", float(a / fps), float(b / fps), tangent_type="free")
        for t, v, a, b in zip(times_s, values, in_tangents, out_tangents, strict=True)
    ]


def keys_to_hermite(
    keys: Sequence[Key], fps: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Non-weighted Bezier keys as glTF CUBICSPLINE data (the inverse of :func:`hermite_to_keys`).

    Returns ``(times_s, values, in_tangents, out_tangents)``; tangents are
    per second.  Raises :class:`ToonfaceError` for a weighted tangent (use
    :func:`write_gltf`, which bakes those).
    """
    for i, k in enumerate(keys):
        if k.interpolation == "bezier" and (
            (i > 0 and k.in_weight != NONWEIGHTED) or (i < len(keys) - 1 and k.out_weight != NONWEIGHTED)
        ):
            raise ToonfaceError(f"key {i} has a weighted tangent, which a Hermite spline cannot hold")
    t = np.array([k.time / fps for k in keys])
    v = np.array([k.value for k in keys])
    a = np.array([k.in_slope * fps for k in keys])
    b = np.array([k.out_slope * fps for k in keys])
    return t, v, a, b


def _is_hermite(k0: Key, k1: Key) -> bool:
    return abs(k0.out_weight - NONWEIGHTED) < 1e-9 and abs(k1.in_weight - NONWEIGHTED) < 1e-9


def hermite_value(t0: Any, v0: Any, b0: Any, t1: Any, v1: Any, a1: Any, t: Any) -> Any:
    """Cubic Hermite through (t0, v0) and (t1, v1) with slopes b0 and a1 (glTF Appendix C)."""
    d = t1 - t0
    s = (t - t0) / d
    return (
        (2 * s**3 - 3 * s**2 + 1) * v0
        + (s**3 - 2 * s**2 + s) * d * b0
        + (-2 * s**3 + 3 * s**2) * v1
        + (s**3 - s**2) * d * a1
    )


def _hermite_slope(t0: Any, v0: Any, b0: Any, t1: Any, v1: Any, a1: Any, t: Any) -> Any:
    d = t1 - t0
    s = (t - t0) / d
    return (
        (6 * s**2 - 6 * s) * v0
        + (3 * s**2 - 4 * s + 1) * d * b0
        + (-6 * s**2 + 6 * s) * v1
        + (3 * s**2 - 2 * s) * d * a1
    ) / d


def _bake_cuts(curve: Curve, segments: Sequence[int], tolerance: float) -> dict[int, list[Knot]]:
    """Interior knots on the curve that make Hermite pieces follow weighted segments ``segments``.

    Every segment's pieces are halved, level by level (each level one
    vectorized evaluation for all segments), until the Hermite piece through
    the exact values and slopes at its ends matches the curve at every
    eighth of the piece, to ``tolerance`` times
    ``max(1, range of the curve's values)``.
    """
    if not segments:
        return {}
    keys = curve.keys
    limit = tolerance * max(1.0, float(np.ptp(curve.values)))
    seg = np.asarray(segments)
    t = curve.times
    pending = np.column_stack(
        [
            seg,
            t[seg],
            [keys[i].value for i in seg],
            [keys[i].out_slope for i in seg],
            t[seg + 1],
            [keys[i + 1].value for i in seg],
            [keys[i + 1].in_slope for i in seg],
        ]
    )
    cuts: dict[int, list[Knot]] = {}
    for _ in range(12):
        if pending.size == 0:
            break
        a, va, sa, b, vb, sb = (pending[:, [j]] for j in range(1, 7))
        probe = a + (b - a) * PROBES
        err = np.abs(hermite_value(a, va, sa, b, vb, sb, probe) - curve.evaluate(probe)).max(axis=1)
        split = pending[err > limit]
        if split.size == 0:
            break
        tm = 0.5 * (split[:, 1] + split[:, 4])
        vm, sm = curve.evaluate(tm), curve.slope(tm)
        for i, tt, vv, ss in zip(split[:, 0].astype(int), tm, vm, sm, strict=True):
            cuts.setdefault(int(i), []).append((float(tt), float(vv), float(ss), float(ss)))
        left = np.column_stack([split[:, :4], tm, vm, sm])
        right = np.column_stack([split[:, 0], tm, vm, sm, split[:, 4:]])
        pending = np.concatenate([left, right])
    return {i: sorted(ks) for i, ks in cuts.items()}


def hermite_knots(curve: Curve, tolerance: float = BAKE_TOL) -> list[Knot]:
    """The curve as a cubic Hermite spline in frames: exact where glTF can be, else within ``tolerance``."""
    keys = curve.keys
    weighted = [
        i
        for i in range(len(keys) - 1)
        if keys[i].interpolation == "bezier" and not _is_hermite(keys[i], keys[i + 1])
    ]
    cuts = _bake_cuts(curve, weighted, tolerance)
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
        else:
            knots.extend(list(c) for c in cuts.get(i, []))
        knots.append(nxt)
    return [tuple(k) for k in knots]  # type: ignore[misc]


def hermite_at(knots: Sequence[Knot], times: NDArray[np.float64]) -> NDArray[np.float64]:
    """(value, in slope, out slope) of a Hermite spline at ``times``, shape (n, 3).

    A time within ``MERGE`` of a knot takes the knot's own values and slopes;
    before the first and after the last knot the spline holds (slopes 0).
    """
    k = np.asarray(knots, dtype=float).reshape(-1, 4)
    kt, kv, ka, kb = k.T
    n = kt.size
    t = np.asarray(times, dtype=float)
    i = np.searchsorted(kt, t)
    at = np.clip(i, 0, n - 1)
    prev = np.clip(i - 1, 0, n - 1)
    hit = (i < n) & (np.abs(kt[at] - t) < MERGE)
    hit_prev = ~hit & (i > 0) & (np.abs(kt[prev] - t) < MERGE)
    knot = np.where(hit, at, prev)
    out = np.empty((t.size, 3))
    on = hit | hit_prev
    out[on, 0] = kv[knot[on]]
    out[on, 1] = np.where((knot[on] > 0) | (t[on] >= kt[0]), ka[knot[on]], 0.0)
    out[on, 2] = kb[knot[on]]
    before = ~on & (i == 0)
    after = ~on & (i == n)
    out[before] = (kv[0], 0.0, 0.0)
    out[after] = (kv[-1], 0.0, 0.0)
    mid = ~on & ~before & ~after
    if np.any(mid):
        lo, hi = i[mid] - 1, i[mid]
        args = (kt[lo], kv[lo], kb[lo], kt[hi], kv[hi], ka[hi], t[mid])
        out[mid, 0] = hermite_value(*args)
        out[mid, 1] = out[mid, 2] = _hermite_slope(*args)
    return out


def union_times(times: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    """The sorted union of key times, times closer than ``MERGE`` to the previous one dropped."""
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


def sampler_kind(curve: Curve) -> str:
    """The glTF interpolation a curve alone needs: ``STEP``, ``LINEAR`` or ``CUBICSPLINE``."""
    interps = {k.interpolation for k in curve.keys[:-1]}
    if interps and interps <= {"constant"}:
        return "STEP"
    return "LINEAR" if interps <= {"linear"} else "CUBICSPLINE"


def sampler_times(curve: Curve, tolerance: float = BAKE_TOL) -> NDArray[np.float64]:
    """The key times (frames) a curve needs on a sampler of its own kind."""
    if sampler_kind(curve) == "CUBICSPLINE":
        return np.array([k[0] for k in hermite_knots(curve, tolerance)])
    return curve.times


def sampler_data(
    curves: list[Curve], fps: float, tolerance: float = BAKE_TOL
) -> tuple[str, NDArray[np.float64], NDArray[np.float64]]:
    """(interpolation, times in seconds, output rows) of curves sharing one sampler.

    Output rows are ``(n, m)`` for LINEAR/STEP and ``(3n, m)`` (in-tangent,
    value, out-tangent per key, tangents per second) for CUBICSPLINE.
    """
    kinds = {sampler_kind(c) for c in curves}
    if kinds <= {"LINEAR"} or kinds <= {"STEP"}:
        union = union_times([c.times for c in curves])
        values = np.column_stack([c.evaluate(union) for c in curves])
        return kinds.pop(), union / fps, values
    knots = [hermite_knots(c, tolerance) for c in curves]
    union = union_times([np.array([k[0] for k in ks]) for ks in knots])
    n, m = union.size, len(curves)
    rows = np.empty((n, 3, m))
    for j, ks in enumerate(knots):
        col = hermite_at(_first_last(ks, union), union)
        rows[:, 0, j] = col[:, 1] * fps
        rows[:, 1, j] = col[:, 0]
        rows[:, 2, j] = col[:, 2] * fps
    return "CUBICSPLINE", union / fps, rows.reshape(3 * n, m)


def group_by_times(
    curves: Sequence[Curve], tolerance: float = BAKE_TOL, slack: float = GROUP_SLACK
) -> list[list[int]]:
    """Indices of ``curves`` in groups that can share a sampler: few groups, few keys.

    Curves of one kind (:func:`sampler_kind`) with the same key times always
    share; then the two groups whose sharing adds the fewest stored keys
    (union of their times x their curves) merge, while the total stays
    within ``slack`` of what one sampler per curve would store.  Groups come
    in the order of their first curve.
    """
    # a group: [id, kind, members, times]; ids key the cache of pairwise merges
    groups: list[Group] = []
    for i, c in enumerate(curves):
        kind, tt = sampler_kind(c), sampler_times(c, tolerance)
        same = next((g for g in groups if g[1] == kind and np.array_equal(g[3], tt)), None)
        if same is None:
            groups.append((len(groups), kind, [i], tt))
        else:
            same[2].append(i)
    base = sum(len(g[2]) * g[3].size for g in groups)
    cost, next_id = base, len(groups)
    cache: dict[tuple[int, int], tuple[int, NDArray[np.float64]]] = {}

    def extra(ga: Group, gb: Group) -> tuple[int, NDArray[np.float64]]:
        key = (ga[0], gb[0])
        if key not in cache:
            u = union_times([ga[3], gb[3]])
            cache[key] = (
                u.size * (len(ga[2]) + len(gb[2])) - ga[3].size * len(ga[2]) - gb[3].size * len(gb[2]),
                u,
            )
        return cache[key]

    while len(groups) > 1:
        pairs = [(extra(ga, gb)[0], a, b) for a, ga in enumerate(groups) for b, gb in enumerate(groups)
                 if a < b and ga[1] == gb[1]]  # fmt: skip
        if not pairs:
            break
        d, a, b = min(pairs)
        if cost + d > base * (1.0 + slack):
            break
        ga, gb = groups[a], groups[b]
        groups[a] = (next_id, ga[1], ga[2] + gb[2], extra(ga, gb)[1])
        next_id += 1
        del groups[b]
        cost += d
    return [sorted(g[2]) for g in sorted(groups, key=lambda g: min(g[2]))]
