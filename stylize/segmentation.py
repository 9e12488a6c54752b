"""Example curve segmentation (paper, section "Example Curve Segmentation").

Every example curve of the database is partitioned top-down and recursively
into a dictionary of :class:`ExampleSegment`: the whole curve, its two halves,
their halves, ... down to segments of at least ``k`` keys.  Each segment keeps
its keys (time, value, interpolation, tangent type, in/out slopes and weights)
with times re-based to start at zero, and the dictionary is searched longest
segment first because style transfers best from large segments.

Where a curve is split
    The paper is silent.  We split at a *salient point*: the interior key of
    largest deviation from the chord joining the segment's first and last key
    (the key an animator would call the extreme of the move), restricted so
    that both children keep at least ``k`` keys.  ``split="middle"`` splits at
    the middle key instead.  The split key belongs to both children, so two
    neighbouring segments of one curve join at a key.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from stylize.errors import ToonfaceError
from stylize.model import INTERPOLATIONS, Curve, Database, Key, bezier_point

Split = Literal["salient", "middle"]


@dataclass(frozen=True, eq=False)
class ExampleSegment:
    """A run of consecutive keys of one example curve, re-based to time zero.

    Parameters
    ----------
    channel : str
        The example curve's channel name.
    source : str
        Name of the example take (its ``meta["name"]`` or ``meta["source"]``).
    first, last : int
        Index of the first and last key in the example curve (inclusive).
    fps : float
        Frame rate the example's key times are counted in.
    parent : Curve
        The example curve the segment was cut from.
    curve_step_rms : float
        RMS of the whole example curve's increments per motion frame
        (:func:`step_rms`); the HMM's lambda is a ratio of these.
    """

    channel: str
    source: str
    first: int
    last: int
    fps: float
    parent: Curve = field(repr=False)
    curve_step_rms: float = 0.0

    @property
    def origin(self) -> float:
        """Time of the segment's first key in the parent curve."""
        return self.parent.keys[self.first].time

    @cached_property
    def keys(self) -> tuple[Key, ...]:
        """The segment's keys with times re-based to start at zero."""
        t0 = self.origin
        return tuple(k.shifted(dt=-t0) for k in self.parent.keys[self.first : self.last + 1])

    @property
    def n_keys(self) -> int:
        return self.last - self.first + 1

    @property
    def duration(self) -> float:
        """Length in example frames."""
        return self.parent.keys[self.last].time - self.origin

    def seconds(self) -> float:
        return self.duration / self.fps

    @cached_property
    def curve(self) -> Curve:
        return Curve(self.channel, list(self.keys))

    def span_frames(self, motion_fps: float, scale: float = 1.0) -> int:
        """Number of motion frames the segment spans when stretched by ``scale``."""
        return max(1, round(self.duration / self.fps * motion_fps * scale))

    def sample_times(self, span: int) -> NDArray[np.float64]:
        """Example times (from zero) of the ``span + 1`` samples of :meth:`samples`."""
        return np.arange(span + 1) * (self.duration / span)

    def samples(self, span: int) -> NDArray[np.float64]:
        """q_s(i): the segment evaluated at ``span + 1`` evenly spaced times.

        Sample ``i`` is at example time ``i * duration / span``, i.e. the
        segment stretched so that it covers ``span`` motion frames exactly.
        """
        return sample_curve(self.parent, self.sample_times(span) + self.origin)


def sample_curve(curve: Curve, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """``curve.evaluate(t)`` for many points at once, faster.

    The same Blender-style evaluation as :meth:`Curve.evaluate` (handle
    correction, then ``x(u) = t``), solved by 14 bisection steps and 3 Newton
    steps instead of 60 bisections; agrees with it to ~1e-12.
    """
    n = len(curve)
    if n < 2 or t.size == 0:
        return curve.evaluate(t) if t.size else np.empty(0)
    kt, kv = curve.times, curve.values
    seg = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, n - 2)
    interp = np.array([INTERPOLATIONS.index(k.interpolation) for k in curve.keys])[seg]
    t0, t1, v0, v1 = kt[seg], kt[seg + 1], kv[seg], kv[seg + 1]
    u_lin = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    out = np.where(interp == 0, v0, v0 + (v1 - v0) * u_lin)
    bez = interp == 2
    if np.any(bez):
        w_out = np.array([k.out_weight for k in curve.keys])
        w_in = np.array([k.in_weight for k in curve.keys])
        s_out = np.array([k.out_slope for k in curve.keys])
        s_in = np.array([k.in_slope for k in curve.keys])
        sb = seg[bez]
        d = (t1 - t0)[bez]
        a, b = w_out[sb] * d, w_in[sb + 1] * d
        total = a + b
        fac = np.where(total > d, d / np.where(total > 0, total, 1.0), 1.0)
        a, b = a * fac, b * fac
        tb = np.clip(t[bez], t0[bez], t1[bez])
        x = np.stack([t0[bez], t0[bez] + a, t1[bez] - b, t1[bez]])
        y = np.stack([v0[bez], v0[bez] + s_out[sb] * a, v1[bez] - s_in[sb + 1] * b, v1[bez]])
        lo, hi = np.zeros_like(tb), np.ones_like(tb)
        for _ in range(14):
            mid = 0.5 * (lo + hi)
            below = bezier_point(x, mid) < tb
            lo = np.where(below, mid, lo)
            hi = np.where(below, hi, mid)
        u = 0.5 * (lo + hi)
        for _ in range(3):
            mu = 1.0 - u
            dx = 3 * mu**2 * (x[1] - x[0]) + 6 * mu * u * (x[2] - x[1]) + 3 * u**2 * (x[3] - x[2])
            fx = bezier_point(x, u) - tb
            ok = np.abs(dx) > 1e-9
            u = np.clip(np.where(ok, u - fx / np.where(ok, dx, 1.0), u), lo, hi)
        out[bez] = bezier_point(y, u)
    out[t <= kt[0]] = kv[0]
    out[t >= kt[-1]] = kv[-1]
    return out


def curve_table(curve: Curve, per_frame: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points (x, y) on the curve, about ``per_frame`` per frame, for ``np.interp``.

    Each Bezier interval is sampled uniformly in its parameter u, where x(u)
    and y(u) are plain cubics (no inversion of x(u) needed), after the same
    handle correction as :meth:`Curve.evaluate`; linear intervals need their
    ends only and constant ones a step.  x is non-decreasing.
    """
    kt, kv = curve.times, curve.values
    n = len(curve)
    if n < 2:
        return kt.copy(), kv.copy()
    interp = np.array([INTERPOLATIONS.index(k.interpolation) for k in curve.keys[:-1]])
    d = np.diff(kt)
    # samples per interval: constant 2 (a step), linear 1 (its start), Bezier ~per_frame per frame
    count = np.where(interp == 2, np.maximum(1, np.ceil(d * per_frame)).astype(np.int64), 1 + (interp == 0))
    seg = np.repeat(np.arange(n - 1), count)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    u = (np.arange(seg.size) - first[seg]) / count[seg]
    t0, t1, v0, v1, dd = kt[seg], kt[seg + 1], kv[seg], kv[seg + 1], d[seg]
    w_out = np.array([k.out_weight for k in curve.keys])[seg]
    w_in = np.array([k.in_weight for k in curve.keys])[seg + 1]
    s_out = np.array([k.out_slope for k in curve.keys])[seg]
    s_in = np.array([k.in_slope for k in curve.keys])[seg + 1]
    a, b = w_out * dd, w_in * dd
    total = a + b
    fac = np.where(total > dd, dd / np.where(total > 0, total, 1.0), 1.0)
    a, b = a * fac, b * fac
    x = bezier_point(np.stack([t0, t0 + a, t1 - b, t1]), u)
    y = bezier_point(np.stack([v0, v0 + s_out * a, v1 - s_in * b, v1]), u)
    it = interp[seg]
    x = np.where(it == 2, x, np.where(u > 0, np.nextafter(t1, t0), t0))
    y = np.where(it == 2, y, v0)
    return np.concatenate([x, kt[-1:]]), np.concatenate([y, kv[-1:]])


def step_rms(curve: Curve, fps: float, motion_fps: float) -> float:
    """RMS of the curve's increments per motion frame (for the HMM's lambda)."""
    if len(curve) < 2:
        return 0.0
    n = max(2, round((curve.end - curve.start) / fps * motion_fps) + 1)
    v = sample_curve(curve, np.linspace(curve.start, curve.end, n))
    return float(np.sqrt(np.mean(np.diff(v) ** 2)))


def _split_index(
    t: NDArray[np.float64], v: NDArray[np.float64], lo: int, hi: int, k: int, split: Split
) -> int:
    """Index of the key where segment ``[lo, hi]`` is split (see module docstring)."""
    a, b = lo + k - 1, hi - k + 1  # both children keep at least k keys
    if split == "middle":
        return (lo + hi) // 2 if a <= (lo + hi) // 2 <= b else a
    idx = np.arange(a, b + 1)
    chord = v[lo] + (v[hi] - v[lo]) * (t[idx] - t[lo]) / (t[hi] - t[lo])
    dev = np.abs(v[idx] - chord)
    return int(idx[np.argmax(dev)])  # first of equal deviations: deterministic


def segment_curve(
    curve: Curve,
    *,
    k: int = 3,
    split: Split = "salient",
    fps: float = 30.0,
    source: str = "",
    motion_fps: float = 60.0,
) -> list[ExampleSegment]:
    """Top-down recursive segmentation of one example curve.

    Parameters
    ----------
    curve : Curve
        The example curve (artist keys).
    k : int
        Minimum keys per segment (>= 2).
    split : {"salient", "middle"}
        Where a segment is split (module docstring).
    fps : float
        The example take's frame rate.
    source : str
        The example take's name, kept on each segment.
    motion_fps : float
        Frame rate of the motion curve (only for the HMM's lambda).

    Returns
    -------
    list of ExampleSegment
        Whole curve first, then its descendants, in pre-order.

    Raises
    ------
    ToonfaceError
        If ``k < 2`` or the curve has fewer than ``k`` keys.
    """
    if k < 2:
        raise ToonfaceError(f"segmentation: k must be at least 2 keys, got {k}")
    if split not in ("salient", "middle"):
        raise ToonfaceError(f"segmentation: unknown split {split!r} (use salient or middle)")
    n = len(curve)
    if n < k:
        raise ToonfaceError(
            f"example curve {curve.name!r} of {source or 'the database'} has {n} keys, fewer than "
            f"k={k}: no segment can be made (lower -k, or drop the curve)"
        )
    t, v = curve.times, curve.values
    rms = step_rms(curve, fps, motion_fps)
    out: list[ExampleSegment] = []
    stack = [(0, n - 1)]
    while stack:
        lo, hi = stack.pop()
        out.append(ExampleSegment(curve.name, source, lo, hi, fps, curve, rms))
        if hi - lo + 1 >= 2 * k - 1:
            s = _split_index(t, v, lo, hi, k, split)
            stack.append((s, hi))
            stack.append((lo, s))
    return out


def take_name(meta: dict, fallback: str) -> str:
    return str(meta.get("name") or meta.get("source") or fallback)


def segment_dictionary(
    database: Database,
    channel: str,
    *,
    k: int = 3,
    split: Split = "salient",
    emotion: str | None = None,
    motion_fps: float = 60.0,
    any_channel: bool = False,
    skip_short: bool = False,
) -> list[ExampleSegment]:
    """The dictionary of segments for one motion channel, longest first.

    Parameters
    ----------
    database : Database
        Example takes.
    channel : str
        The motion channel to be stylized.
    k, split
        As in :func:`segment_curve`.
    emotion : str, optional
        Use only example takes of this emotion.
    any_channel : bool
        Use every example curve for every channel (a scale-free SAX search
        over a library whose channel names differ from the take's, e.g. the
        Noto Lottie curves).
    skip_short : bool
        Skip example curves with fewer than ``k`` keys instead of raising.
    """
    segs: list[ExampleSegment] = []
    for i, tk in enumerate(database.takes):
        if emotion is not None and tk.meta.get("emotion") != emotion:
            continue
        curves: Iterable[Curve] = (
            tk.curves.values() if any_channel else ([tk.curves[channel]] if channel in tk.curves else [])
        )
        for c in curves:
            if skip_short and len(c) < k:
                continue
            segs.extend(
                segment_curve(
                    c,
                    k=k,
                    split=split,
                    fps=tk.fps,
                    source=take_name(tk.meta, f"take {i}"),
                    motion_fps=motion_fps,
                )
            )
    # Longest first (the paper); ties in a stable, reproducible order.
    segs.sort(key=lambda s: -s.seconds())
    return segs
