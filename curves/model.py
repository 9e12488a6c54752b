"""The curve data model: Key, Curve, Take, Database.

A :class:`Key` holds what an animator keys: time (in frames), value,
the interpolation of the segment that *leaves* the key (Blender's convention),
and the in/out tangents as a slope (value units per frame) and a weight.

Tangent weight
    The weight is the handle's length along the time axis as a fraction of
    the neighbouring interval: the out handle of key ``i`` sits at
    ``(t_i + w_out*(t_{i+1}-t_i), v_i + s_out*w_out*(t_{i+1}-t_i))`` and the in
    handle of key ``i+1`` at ``(t_{i+1} - w_in*(t_{i+1}-t_i), v_{i+1} - s_in*w_in*(...))``.
    ``1/3`` is a non-weighted (Hermite-equivalent) tangent, as Maya's
    non-weighted curves and glTF CUBICSPLINE are.  Blender handles and Maya
    angle/weight pairs both map to slope and weight exactly.

Evaluation
    A ``constant`` segment holds the leaving key's value, a ``linear`` one is
    the straight line between the keys, and a ``bezier`` one is the cubic
    Bezier in *both* time and value that :mod:`curves.bezier` solves as
    Blender 5 evaluates F-curves (handles shortened to the interval, the
    first crossing where they fold back in time).  Before the first and after
    the last key the curve holds its end values (constant extrapolation, the
    default in Blender and Maya).

Guarantees
    ``Curve.evaluate`` agrees with bpy's ``fcurve.evaluate`` to 1e-6
    (``tests/test_blender_eval.py``), passes through the keys and holds outside
    them, and ``Curve.slope`` is its derivative; a bad key raises naming the
    channel and key (``tests/test_model.py``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from common.errors import ToonfaceError
from curves.bezier import bezier_derivative, bezier_point, segment_controls, solve_bezier_u

Interpolation = Literal["constant", "linear", "bezier"]
INTERPOLATIONS: tuple[str, ...] = ("constant", "linear", "bezier")
TANGENT_TYPES: tuple[str, ...] = (
    "auto",
    "auto_clamped",
    "vector",
    "free",
    "aligned",
    "flat",
    "linear",
    "step",
    "spline",
    "clamped",
    "plateau",
    "fixed",
)
NONWEIGHTED = 1.0 / 3.0


@dataclass(frozen=True, slots=True)  # slots: a dense take holds millions of keys
class Key:
    """One keyframe.

    Parameters
    ----------
    time : float
        Frame number (may be fractional).
    value : float
        Value of the channel at ``time``.
    interpolation : {"constant", "linear", "bezier"}
        Interpolation of the segment from this key to the next.
    in_slope, out_slope : float
        Tangent slopes in value units per frame.
    in_weight, out_weight : float
        Handle lengths as fractions of the neighbouring interval (1/3 = non-weighted).
    tangent_type : str
        The tangent type as the source names it (kept for round trips).
    breakdown : bool
        Maya's breakdown flag.
    """

    time: float
    value: float
    interpolation: Interpolation = "bezier"
    in_slope: float = 0.0
    out_slope: float = 0.0
    in_weight: float = NONWEIGHTED
    out_weight: float = NONWEIGHTED
    tangent_type: str = "auto_clamped"
    breakdown: bool = False

    def shifted(self, dt: float = 0.0, dv: float = 0.0) -> Key:
        """The same key moved by ``dt`` frames and ``dv`` value units."""
        return replace(self, time=self.time + dt, value=self.value + dv)


def _check_finite(name: str, what: str, arr: NDArray[np.float64]) -> None:
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ToonfaceError(f"channel {name!r}: key {int(bad[0])} has a non-finite {what}")


@dataclass
class Curve:
    """A named animation channel: keys sorted by strictly increasing time."""

    name: str
    keys: list[Key] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.keys = list(self.keys)
        self.validate()

    # -- construction -----------------------------------------------------
    @classmethod
    def from_samples(
        cls,
        name: str,
        values: ArrayLike,
        start: float = 0.0,
        step: float = 1.0,
        interpolation: Interpolation = "linear",
    ) -> Curve:
        """A dense curve: one linear key per sample (how mocap arrives)."""
        v = np.asarray(values, dtype=float)
        t = start + step * np.arange(v.size)
        slopes = np.zeros_like(v)
        if v.size > 1:
            slopes = np.gradient(v, t)
        keys = [
            Key(float(ti), float(vi), interpolation, float(si), float(si), tangent_type="linear")
            for ti, vi, si in zip(t, v, slopes, strict=True)
        ]
        return cls(name, keys)

    def validate(self) -> None:
        """Raise :class:`ToonfaceError` on NaN/inf or non-increasing key times."""
        if not self.keys:
            return
        t = self.times
        _check_finite(self.name, "time", t)
        _check_finite(self.name, "value", self.values)
        for attr in ("in_slope", "out_slope", "in_weight", "out_weight"):
            _check_finite(self.name, attr, np.array([getattr(k, attr) for k in self.keys]))
        d = np.diff(t)
        bad = np.flatnonzero(d <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise ToonfaceError(
                f"channel {self.name!r}: key {i} at time {t[i]:g} does not come after "
                f"key {i - 1} at time {t[i - 1]:g} (key times must increase)"
            )
        for i, k in enumerate(self.keys):
            if k.interpolation not in INTERPOLATIONS:
                raise ToonfaceError(
                    f"channel {self.name!r}: key {i} has unknown interpolation {k.interpolation!r}"
                )
            if k.in_weight < 0 or k.out_weight < 0:
                raise ToonfaceError(f"channel {self.name!r}: key {i} has a negative tangent weight")

    # -- views ------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.keys)

    def __iter__(self) -> Iterator[Key]:
        return iter(self.keys)

    @property
    def times(self) -> NDArray[np.float64]:
        return np.fromiter((k.time for k in self.keys), float, len(self.keys))

    @property
    def values(self) -> NDArray[np.float64]:
        return np.fromiter((k.value for k in self.keys), float, len(self.keys))

    @property
    def start(self) -> float:
        return self.keys[0].time if self.keys else 0.0

    @property
    def end(self) -> float:
        return self.keys[-1].time if self.keys else 0.0

    def handles(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Absolute Bezier handle positions, Blender style.

        Returns ``(left, right)``, each an ``(n, 2)`` array of (frame, value).
        The left handle of the first key and the right handle of the last key
        have no neighbouring interval; they use the interval on the other side
        (as Blender draws them).
        """
        n = len(self.keys)
        t = self.times
        dt = np.diff(t)
        left = np.empty((n, 2))
        right = np.empty((n, 2))
        for i, k in enumerate(self.keys):
            d_prev = dt[i - 1] if i > 0 else (dt[0] if n > 1 else 1.0)
            d_next = dt[i] if i < n - 1 else (dt[-1] if n > 1 else 1.0)
            lx = k.in_weight * d_prev
            rx = k.out_weight * d_next
            left[i] = (k.time - lx, k.value - k.in_slope * lx)
            right[i] = (k.time + rx, k.value + k.out_slope * rx)
        return left, right

    # -- evaluation -------------------------------------------------------
    def evaluate(self, t: ArrayLike) -> NDArray[np.float64]:
        """Evaluate the curve at frame(s) ``t`` exactly (see module docstring)."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        n = len(self.keys)
        if n == 0:
            raise ToonfaceError(f"channel {self.name!r} has no keys to evaluate")
        kt = self.times
        kv = self.values
        out = np.empty_like(tt)
        if n == 1:
            out[:] = kv[0]
            return out.reshape(np.shape(t))
        seg = np.clip(np.searchsorted(kt, tt, side="right") - 1, 0, n - 2)
        before = tt <= kt[0]
        after = tt >= kt[-1]
        t0 = kt[seg]
        t1 = kt[seg + 1]
        v0 = kv[seg]
        v1 = kv[seg + 1]
        interp = np.array([INTERPOLATIONS.index(k.interpolation) for k in self.keys])[seg]
        u_lin = (tt - t0) / (t1 - t0)
        out = np.where(interp == 0, v0, v0 + (v1 - v0) * u_lin)
        bez = (interp == 2) & ~before & ~after
        if np.any(bez):
            out[bez] = self._eval_bezier(tt[bez], seg[bez])
        out[before] = kv[0]
        out[after] = kv[-1]
        return out.reshape(np.shape(t))

    def _bezier_controls(self, seg: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Control points (time, value), each shaped (4, m), of Bezier segments ``seg``."""
        kt = self.times
        kv = self.values
        w_out = np.array([k.out_weight for k in self.keys])
        w_in = np.array([k.in_weight for k in self.keys])
        s_out = np.array([k.out_slope for k in self.keys])
        s_in = np.array([k.in_slope for k in self.keys])
        return segment_controls(
            kt[seg], kt[seg + 1], kv[seg], kv[seg + 1], w_out[seg], s_out[seg], w_in[seg + 1], s_in[seg + 1]
        )

    def _eval_bezier(self, tt: NDArray[np.float64], seg: NDArray[np.int64]) -> NDArray[np.float64]:
        intervals, rows = np.unique(seg, return_inverse=True)  # controls once per interval
        x, y = self._bezier_controls(intervals)
        u = solve_bezier_u(x, tt, rows)
        return bezier_point(y[:, rows], u)

    def slope(self, t: ArrayLike) -> NDArray[np.float64]:
        """Exact derivative (value units per frame) of :meth:`evaluate` at frame(s) ``t``.

        At a key the slope of the segment leaving it is returned; outside the
        keyed range, and on constant segments, it is 0.  Where a Bezier
        segment's time handle is zero-length (``dx/du = 0``) the slope is the
        limit along the curve's value handle, or 0 if that is zero too.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        n = len(self.keys)
        out = np.zeros_like(tt)
        if n < 2:
            return out.reshape(np.shape(t))
        kt = self.times
        kv = self.values
        seg = np.clip(np.searchsorted(kt, tt, side="right") - 1, 0, n - 2)
        inside = (tt >= kt[0]) & (tt < kt[-1])
        interp = np.array([INTERPOLATIONS.index(k.interpolation) for k in self.keys])[seg]
        lin = inside & (interp == 1)
        out[lin] = ((kv[seg + 1] - kv[seg]) / (kt[seg + 1] - kt[seg]))[lin]
        bez = inside & (interp == 2)
        if np.any(bez):
            x, y = self._bezier_controls(seg[bez])
            u = solve_bezier_u(x, tt[bez])
            dx = bezier_derivative(x, u)
            dy = bezier_derivative(y, u)
            safe = np.abs(dx) > 1e-12
            out[bez] = np.where(safe, dy / np.where(safe, dx, 1.0), 0.0)
        return out.reshape(np.shape(t))

    def sample(
        self, fps: float, source_fps: float, start: float | None = None, end: float | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Dense samples at ``fps`` of a curve keyed at ``source_fps`` frames.

        Returns ``(frames_at_source_rate, values)``; both ends inclusive.
        """
        s = self.start if start is None else start
        e = self.end if end is None else end
        step = source_fps / fps
        n = math.floor((e - s) / step + 1e-9) + 1
        frames = s + step * np.arange(n)
        return frames, self.evaluate(frames)

    def copy(self, name: str | None = None, keys: Iterable[Key] | None = None) -> Curve:
        return Curve(self.name if name is None else name, list(self.keys if keys is None else keys))


@dataclass
class Take:
    """A set of curves sharing a frame rate.

    ``fps`` is the rate the key times are counted in; ``meta`` carries source
    metadata (file, emotion, sentence, credit, how many frames a reader filled).
    """

    curves: dict[str, Curve]
    fps: float = 30.0
    rig: str = "arkit"
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise ToonfaceError(f"take fps must be a positive number, got {self.fps!r}")
        for name, c in self.curves.items():
            if c.name != name:
                raise ToonfaceError(f"take curve stored under {name!r} is named {c.name!r}")

    @classmethod
    def from_curves(cls, curves: Iterable[Curve], **kw: Any) -> Take:
        return cls({c.name: c for c in curves}, **kw)

    @property
    def channels(self) -> list[str]:
        return list(self.curves)

    @property
    def start(self) -> float:
        keyed = [c.start for c in self.curves.values() if c.keys]
        return min(keyed) if keyed else 0.0

    @property
    def end(self) -> float:
        keyed = [c.end for c in self.curves.values() if c.keys]
        return max(keyed) if keyed else 0.0

    @property
    def duration(self) -> float:
        """Duration in seconds from the first to the last key."""
        return (self.end - self.start) / self.fps

    @property
    def key_count(self) -> int:
        return sum(len(c) for c in self.curves.values())

    @property
    def filled_frames(self) -> int:
        """Frames a reader filled to put dense mocap on a uniform time base."""
        return int(self.meta.get("filled_frames", 0))

    def __getitem__(self, name: str) -> Curve:
        try:
            return self.curves[name]
        except KeyError:
            raise ToonfaceError(f"take has no channel {name!r}") from None

    def subset(self, channels: Iterable[str]) -> Take:
        return Take({n: self[n] for n in channels}, self.fps, self.rig, dict(self.meta))


@dataclass
class Database:
    """Example takes (artist-keyed), indexed by channel and emotion.

    Each take's emotion is ``take.meta["emotion"]`` (may be absent).
    """

    takes: list[Take] = field(default_factory=list)

    @property
    def channels(self) -> list[str]:
        seen: dict[str, None] = {}
        for tk in self.takes:
            seen.update(dict.fromkeys(tk.curves))
        return list(seen)

    @property
    def emotions(self) -> list[str]:
        return sorted({str(tk.meta["emotion"]) for tk in self.takes if "emotion" in tk.meta})

    def curves(self, channel: str, emotion: str | None = None) -> list[tuple[Take, Curve]]:
        """Every example curve for ``channel`` (optionally of one emotion)."""
        out = []
        for tk in self.takes:
            if emotion is not None and tk.meta.get("emotion") != emotion:
                continue
            if channel in tk.curves:
                out.append((tk, tk.curves[channel]))
        return out

    def index(self) -> Mapping[tuple[str, str | None], list[Curve]]:
        idx: dict[tuple[str, str | None], list[Curve]] = {}
        for tk in self.takes:
            for name, c in tk.curves.items():
                idx.setdefault((name, tk.meta.get("emotion")), []).append(c)
        return idx
