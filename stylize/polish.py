"""The refined takes: a documented, deterministic stand-in for an animator's polish.

In the paper's experiment 2 a professional animator polished five of the
synthesized clips for about 30 minutes each ("small refinements", "fix
artifacts"), leaving the mouth alone because the lip sync was mocap.  We
have no animator, so the default protocol's refined takes come from this
fixed sequence of the clean-up passes an animator typically makes on a
curve, applied to every stylized channel and to none of the kept mocap
channels (dense curves, more than a key per two frames, are mocap and are
left alone too):

1. **merge crowded keys**: of two keys closer than ``min_gap_frames``, the
   later one goes (the last key of the curve never goes), removing the
   jitter of short segments back to back;
2. **simplify**: repeatedly remove the interior key whose removal changes the
   curve least, while that change (max over the frames it affects) stays
   under ``simplify_tolerance``;
3. **push the poses**: every key's deviation from the curve's rest value
   (the median of its values over time) is scaled by ``exaggeration``, its
   tangent slopes with it;
4. **flat extremes**: a key higher (or lower) than both neighbours gets flat
   tangents, so the curve does not overshoot the pose between keys;
5. **clamp** each key's value into *that channel's own range*, flat tangents
   on a clamped key: the range the channel's source (the mocap, when
   :func:`polish_take` is given it) spans, else the range the stylized
   curve spans before polishing.  A signed channel (``headYaw`` in radians,
   ``[-0.108, 0.013]``) keeps its sign, and a blendshape weight stays inside
   the weights its mocap reached (so inside ``[0, 1]``).  Clamping never
   moves a key outside the values its own source took.  ``value_range`` set
   to ``None`` turns this step off; its bounds are no longer used.

The result is the same for the same input and parameters; it is a stand-in
and the report says so.  ``tests/test_stylize_polish.py`` checks each pass
(``test_signed_channel_is_clamped_to_its_own_range``,
``test_clamp_range_comes_from_the_source_take`` for step 5).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from curves.model import Curve, Key, Take
from data_schema.protocol import PolishConfig


def merge_crowded(keys: Sequence[Key], min_gap: float) -> list[Key]:
    """Drop keys closer than ``min_gap`` frames to the previous kept key (step 1)."""
    if min_gap <= 0 or len(keys) < 3:
        return list(keys)
    out = [keys[0]]
    for k in keys[1:-1]:
        if k.time - out[-1].time >= min_gap:
            out.append(k)
    last = keys[-1]
    if len(out) > 1 and last.time - out[-1].time < min_gap:
        out.pop()
    out.append(last)
    return out


def removal_errors(keys: Sequence[Key]) -> np.ndarray:
    """For each interior key, the max change of the curve over its span if it alone were removed.

    A segment depends only on its two keys, so removing every odd (or every
    even) interior key at once gives, on each span ``i-1 .. i+1``, exactly the
    curve without key ``i``: three evaluations measure every candidate.
    Entry 0 and the last entry (the end keys, never removed) are ``inf``.
    """
    n = len(keys)
    err = np.full(n, np.inf)
    if n < 3:
        return err
    t = np.array([k.time for k in keys])
    spans = [np.linspace(t[i - 1], t[i + 1], max(8, int(np.ceil(t[i + 1] - t[i - 1])) * 2 + 1))
             for i in range(1, n - 1)]  # fmt: skip
    frames = np.concatenate(spans)
    owner = np.repeat(np.arange(1, n - 1), [len(f) for f in spans])
    before = Curve("c", list(keys)).evaluate(frames)
    after = np.empty_like(before)
    for parity in (1, 0):
        drop = {i for i in range(1, n - 1) if i % 2 == parity}
        mask = owner % 2 == parity
        after[mask] = Curve("c", [k for i, k in enumerate(keys) if i not in drop]).evaluate(frames[mask])
    err[1:-1] = 0.0
    np.maximum.at(err, owner, np.abs(after - before))
    return err


def simplify(curve: Curve, tolerance: float) -> Curve:
    """Greedy key removal while the curve changes by less than ``tolerance`` (step 2).

    Each step removes the interior key whose removal changes the curve least
    (max over its span, sampled every half frame), while that is under the
    tolerance.
    """
    keys = list(curve.keys)
    while tolerance > 0 and len(keys) > 2:
        errors = removal_errors(keys)
        j = int(np.argmin(errors))
        if not errors[j] < tolerance:
            break
        del keys[j]
    return Curve(curve.name, keys)


def exaggerate(keys: Sequence[Key], factor: float, rest: float) -> list[Key]:
    """Scale each key's deviation from ``rest`` (and its slopes) by ``factor`` (step 3)."""
    return [
        replace(
            k,
            value=rest + factor * (k.value - rest),
            in_slope=factor * k.in_slope,
            out_slope=factor * k.out_slope,
        )
        for k in keys
    ]


def flatten_extremes(keys: Sequence[Key]) -> list[Key]:
    """Flat tangents on keys higher or lower than both neighbours (step 4)."""
    out = list(keys)
    for i in range(1, len(keys) - 1):
        a, b, c = keys[i - 1].value, keys[i].value, keys[i + 1].value
        if (b >= a and b >= c) or (b <= a and b <= c):
            out[i] = replace(keys[i], in_slope=0.0, out_slope=0.0, tangent_type="flat")
    return out


def clamp(keys: Sequence[Key], lo: float, hi: float) -> list[Key]:
    """Clamp values into [lo, hi]; a clamped key gets flat tangents (step 5)."""
    out = []
    for k in keys:
        v = min(max(k.value, lo), hi)
        out.append(
            k if v == k.value else replace(k, value=v, in_slope=0.0, out_slope=0.0, tangent_type="flat")
        )
    return out


def value_bounds(curve: Curve) -> tuple[float, float]:
    """(lowest, highest) value ``curve`` takes: over its keys and at every whole frame it spans."""
    if not curve.keys:
        raise ValueError(f"channel {curve.name!r} has no keys")
    vals = np.concatenate([curve.values, curve.evaluate(np.arange(np.ceil(curve.start), curve.end + 1e-9))])
    return float(vals.min()), float(vals.max())


def polish_curve(curve: Curve, params: PolishConfig, bounds: tuple[float, float] | None = None) -> Curve:
    """The five polish steps on one curve (see the module docstring).

    ``bounds`` is the range step 5 clamps into (default: the curve's own
    :func:`value_bounds` before polishing); ``params.value_range=None`` skips step 5.
    """
    if len(curve.keys) < 2:
        return curve.copy()
    dense = curve.evaluate(np.arange(np.floor(curve.start), np.ceil(curve.end) + 1))
    rest = float(np.median(dense))
    c = Curve(curve.name, merge_crowded(curve.keys, params.min_gap_frames))
    c = simplify(c, params.simplify_tolerance)
    keys = exaggerate(c.keys, params.exaggeration, rest)
    if params.flatten_extremes:
        keys = flatten_extremes(keys)
    if params.value_range is not None:
        keys = clamp(keys, *(value_bounds(curve) if bounds is None else bounds))
    return Curve(curve.name, keys)


def _is_dense(c: Curve) -> bool:
    """More than one key per two frames: mocap, which the animator leaves alone."""
    return len(c.keys) > 0.5 * max(1.0, c.end - c.start)


def polish_take(
    take: Take, params: PolishConfig, keep: Sequence[str] = (), source: Take | None = None
) -> Take:
    """The refined take: every channel polished except ``keep`` (the mocap mouth and jaw).

    ``source`` (the mocap the take was stylized from) gives each channel the
    range step 5 clamps into; a channel it lacks (or with no source) is
    clamped to its own range before polishing.
    """
    kept = set(keep)

    def bounds(name: str) -> tuple[float, float] | None:
        if source is not None and name in source.curves and source.curves[name].keys:
            return value_bounds(source.curves[name])
        return None

    curves = {
        name: c.copy() if name in kept or _is_dense(c) else polish_curve(c, params, bounds(name))
        for name, c in take.curves.items()
    }
    meta = dict(take.meta, polished=True, polish=params.model_dump(mode="json"))
    return Take(curves, take.fps, take.rig, meta)
