"""Queries, profiles and matches: what goes into a matcher and what comes out.

A :class:`Query` is an :class:`~stylize.segmentation.ExampleSegment` stretched
onto a number of motion frames (Keogh's uniform scaling, :func:`make_queries`);
a matcher returns one :class:`Profile` per query, a distance for each
candidate span; :mod:`stylize.coverage` turns accepted candidates into
:class:`Match` es, which :mod:`stylize.warping` replaces by the segment's keys.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from stylize._query_kernel import read_table
from stylize.segmentation import ExampleSegment, curve_table, span_table

__all__ = ["Match", "Profile", "Query", "make_queries"]

TABLE_STEP = 1.0 / 8.0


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
