"""The one matcher interface and its result type.

A matcher compares every query (an :class:`~stylize.segmentation.ExampleSegment`
stretched onto a number of motion frames, Keogh's uniform scaling) with every
subsequence of a :class:`MotionCurve` and returns one :class:`Profile` per
query: a distance for each candidate span.  :mod:`stylize.coverage` then
accepts matches longest segment first without overlap, and
:mod:`stylize.warping` replaces each matched span by the segment's keys.

``MATCHERS`` maps the method names ``distance``, ``sax`` and ``hmm`` to the
functions ``profiles(motion, segments, **params) -> list[Profile]``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy.signal import savgol_filter

from stylize.errors import ToonfaceError
from stylize.matchers._query_kernel import read_table
from stylize.model import Curve
from stylize.segmentation import ExampleSegment, curve_table, span_table

__all__ = [
    "MATCHERS",
    "Match",
    "MotionCurve",
    "Profile",
    "Query",
    "make_queries",
    "motion_curve",
    "motion_curves",
]

RANGE_FLOOR = 1e-6
STACK_WINDOW = 7  # savgol windows up to this are exact on stacked rows (motion_curves)
TABLE_STEP = 1.0 / 8.0


@dataclass(frozen=True, eq=False)
class MotionCurve:
    """A dense motion curve p(t): one sample per frame of the take.

    ``p`` are the raw samples; ``smooth`` and ``slope`` are the
    Savitzky-Golay smoothed values and first derivative (per frame): what
    the performer meant, without tracker jitter.  Join values and tangents
    are taken from these, the reported deviation from ``p``.  ``curvature``
    is the smoothed second derivative (the HMM's features; NaN if
    :func:`motion_curve` was told not to compute it).
    """

    name: str
    p: NDArray[np.float64]
    fps: float
    start: float  # take frame of sample 0
    smooth: NDArray[np.float64]
    slope: NDArray[np.float64]
    curvature: NDArray[np.float64]

    @property
    def n(self) -> int:
        return int(self.p.size)

    @cached_property
    def range(self) -> float:
        """The channel's value range (floored), the scale of every threshold."""
        return max(float(np.ptp(self.p)), RANGE_FLOOR)


def motion_curve(
    curve: Curve, fps: float, *, smooth_frames: int = 7, path: str = "", curvature: bool = True
) -> MotionCurve:
    """Sample a dense mocap curve at every frame and smooth it.

    ``curvature=False`` skips the second derivative, which only the HMM's
    features read (a third of the smoothing's cost); ``MotionCurve.curvature``
    is then NaN, so that a reader that needs it fails loudly.

    Raises
    ------
    ToonfaceError
        If the curve has NaNs, fewer than 4 keys, or gaps (keys more than
        1.5 frames apart): stylize expects dense mocap with a key per frame.
    """
    return motion_curves([curve], fps, smooth_frames=smooth_frames, path=path, curvature=curvature)[0]


def motion_curves(
    curves: Sequence[Curve], fps: float, *, smooth_frames: int = 7, path: str = "", curvature: bool = True
) -> list[MotionCurve]:
    """:func:`motion_curve` of several curves (a take's channels).

    With a window of up to ``STACK_WINDOW`` frames (the default is 7),
    curves of equal length are smoothed together: one ``savgol_filter`` per
    derivative along the rows of their stacked samples, which is the filter
    of each row on its own, to the bit (its edge fits are one least-squares
    solve with a right-hand side per row; tested).  With longer windows
    LAPACK solves several right-hand sides in another order, so the edge
    samples would differ in the last bits: those curves are filtered one
    at a time.  Curves are checked in order, so the first bad one is the
    one named.
    """
    sampled = [_sampled(c, path) for c in curves]
    out: list[MotionCurve | None] = [None] * len(sampled)
    win = smooth_frames | 1
    by_n: dict[int, list[int]] = {}
    for i, (p, _) in enumerate(sampled):
        if smooth_frames > 3 and p.size > smooth_frames:
            # one group per length when stacking is exact, else one group per curve
            by_n.setdefault(p.size if win <= STACK_WINDOW else -1 - i, []).append(i)
        else:
            s1 = np.gradient(p)
            out[i] = MotionCurve(curves[i].name, p, fps, sampled[i][1], p.copy(), s1, np.gradient(s1))
    for idx in by_n.values():
        P = np.stack([sampled[i][0] for i in idx])
        n = P.shape[1]
        S = savgol_filter(P, win, 3, mode="interp", axis=-1)
        S1 = savgol_filter(P, win, 3, deriv=1, mode="interp", axis=-1)
        S2 = savgol_filter(P, win, 3, deriv=2, mode="interp", axis=-1) if curvature else None
        for r, i in enumerate(idx):
            s2 = S2[r] if S2 is not None else np.full(n, np.nan)
            out[i] = MotionCurve(curves[i].name, sampled[i][0], fps, sampled[i][1], S[r], S1[r], s2)
    return [m for m in out if m is not None]


def _sampled(curve: Curve, path: str) -> tuple[NDArray[np.float64], float]:
    """The curve at every frame from its first key to its last, checked (see :func:`motion_curve`)."""
    where = f"{path}: " if path else ""
    t, v = curve.times, curve.values
    if t.size < 4:
        raise ToonfaceError(
            f"{where}channel {curve.name!r} has {t.size} keys; a mocap take needs a key per frame"
        )
    if not np.all(np.isfinite(v)) or not np.all(np.isfinite(t)):
        raise ToonfaceError(f"{where}channel {curve.name!r} has NaN values; fill or drop them first")
    d = np.diff(t)
    if np.any(d > 1.5):
        i = int(np.argmax(d > 1.5))
        raise ToonfaceError(
            f"{where}channel {curve.name!r} has a gap of {d[i]:g} frames after key {i} (frame {t[i]:g}); "
            "stylize expects dense mocap with a key per frame (resample or fill the gap first)"
        )
    n = round(t[-1] - t[0]) + 1
    p = curve.evaluate(t[0] + np.arange(n))
    if not np.all(np.isfinite(p)):
        raise ToonfaceError(f"{where}channel {curve.name!r} evaluates to NaN")
    return p, float(t[0])


@dataclass(frozen=True, eq=False)
class Query:
    """An example segment stretched onto ``span`` motion frames (``span + 1`` samples)."""

    segment: ExampleSegment
    span: int
    q: NDArray[np.float64]
    scale: float = 1.0  # Keogh's ScalingFactor: matched length / the segment's own length

    @property
    def m(self) -> int:
        return int(self.q.size)


def make_queries(
    segments: Sequence[ExampleSegment],
    motion_fps: float,
    n_frames: int,
    scales: Sequence[float] = (1.0,),
    tables: dict | None = None,
    spans: NDArray[np.int64] | None = None,
) -> list[Query]:
    """Every segment at every uniform scale that fits in ``n_frames`` samples.

    The samples are read from a table of points on the example curve about
    ``TABLE_STEP`` motion frames apart (:func:`curve_table`, linear
    interpolation; below 1e-4 of a blink's range), which is what makes a
    large database cheap to query.  ``tables`` (a dict) caches them across calls;
    ``spans`` (optional) are the segments' :func:`~stylize.segmentation.span_table`
    at ``scales``, which a caller querying one dictionary round by round makes once.

    Keogh's uniform scaling (the paper's ScalingFactor): a segment of
    ``q_length`` is compared at lengths ``ScalingFactor * q_length``.  We
    stretch the whole segment uniformly rather than only its middle part
    q_m, so that the artist's tangents stay unbroken inside the segment.
    Queries come segment by segment, each segment's in the order of ``scales``,
    a span that an earlier scale of the segment gave already left out.
    """
    if not len(segments):
        return []
    if spans is None:
        spans = span_table(segments, motion_fps, scales)
    ok = (spans + 1 <= n_frames) & (spans >= 2)
    for j in range(1, spans.shape[1]):  # a span already made for this segment is not made again
        for i in range(j):
            ok[:, j] &= ~(ok[:, i] & (spans[:, i] == spans[:, j]))
    rows, cols = np.nonzero(ok)  # segment by segment, scales in order
    if not rows.size:
        return []
    plan_spans = spans[rows, cols]
    dur = np.fromiter((sg.duration for sg in segments), float, len(segments))[rows]
    origin = np.fromiter((sg.origin for sg in segments), float, len(segments))[rows]
    fps = np.fromiter((sg.fps for sg in segments), float, len(segments))[rows]
    sizes = plan_spans + 1
    ends = np.cumsum(sizes)
    which = np.repeat(np.arange(rows.size), sizes)
    # every query's sample times at once: i * duration / span + origin (sample_times)
    times = (np.arange(int(ends[-1])) - np.repeat(ends - sizes, sizes)) * (dur / plan_spans)[which] + origin[
        which
    ]
    flat = np.empty(times.size)
    # Evaluate each parent example curve once, on a table TABLE_STEP of a motion
    # frame fine, and read every query's samples from it by linear interpolation.
    parent_of = [id(sg.parent) for sg in segments]
    planned = rows.tolist()
    for pid in dict.fromkeys(parent_of[r] for r in planned):
        seg = segments[parent_of.index(pid)]
        key = (pid, motion_fps)
        if tables is None or key not in tables:
            made = (seg.parent, *curve_table(seg.parent, motion_fps / seg.fps / TABLE_STEP))
            if tables is not None:
                tables[key] = made
        else:
            made = tables[key]
        _, grid, table = made
        mine = np.flatnonzero([parent_of[r] == pid for r in planned])
        read_table(flat, times, (ends - sizes)[mine], sizes[mine], grid, table)
    # Keogh's ScalingFactor: matched length / the segment's own length in motion frames
    scale = plan_spans / ((dur / fps) * motion_fps)
    starts = (ends - sizes).tolist()
    return [
        Query(segments[r], sp, flat[a : a + sp + 1], sc)
        for r, sp, a, sc in zip(planned, plan_spans.tolist(), starts, scale.tolist(), strict=True)
    ]


@dataclass(eq=False)
class Profile:
    """Distances of one query to candidate spans of the motion curve.

    ``starts[i]``..``ends[i]`` (inclusive sample indices) is candidate ``i``
    and ``dist[i]`` its distance on the method's threshold scale; ``inf``
    where the candidate is ruled out.  ``tiebreak`` (optional) orders equal
    distances.  ``path(i)`` returns the time map of candidate ``i`` as
    ``(example_times, motion_samples)``, both increasing.
    """

    query: Query
    starts: NDArray[np.int64]
    ends: NDArray[np.int64]
    dist: NDArray[np.float64]
    tiebreak: NDArray[np.float64] | None = None
    path: Callable[[int], tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None

    def time_map(self, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if self.path is not None:
            return self.path(i)
        seg = self.query.segment
        return (np.array([0.0, seg.duration]), np.array([float(self.starts[i]), float(self.ends[i])]))


@dataclass(frozen=True, eq=False)
class Match:
    """An accepted match: motion samples ``start``..``end`` take the segment's keys."""

    segment: ExampleSegment
    start: int
    end: int
    scale: float
    distance: float
    example_times: NDArray[np.float64] = field(repr=False)
    motion_samples: NDArray[np.float64] = field(repr=False)


class _Lazy(dict):
    """Imports a matcher module on first use."""

    def __missing__(self, key: str) -> Callable[..., list[Profile]]:
        if key not in ("distance", "sax", "hmm"):
            raise ToonfaceError(f"unknown method {key!r} (use distance, sax or hmm)")
        fn = importlib.import_module(f"stylize.matchers.{key}").profiles
        self[key] = fn
        return fn


MATCHERS: dict[str, Callable[..., list[Profile]]] = _Lazy()
