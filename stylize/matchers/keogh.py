"""Keogh's scaling as the paper states it (``scaling="keogh"``), for the distance and SAX matchers.

Paper, "For scale invariance, we adopted Keogh's approach": each example segment q
is divided into q_l, q_m, q_r; a match is found for q_l and for q_r, and the middle
is compressed or stretched between them, with

    ScalingFactor = (q_r(x1) - q_l(x1)) / q_length                  (paper, eq. for ScalingFactor)

(x1: the start of each part's match; q_length: the segment's own length).  For a
:class:`~stylize.queries.KeoghQuery` (the split and the stretched middles it may
take, :func:`stylize.queries.make_keogh_queries`) :func:`keogh_profiles` does:

1. q_l and q_r are matched by the matcher's own profile (``part_profiles``):
   ``d_l(a)``, ``d_r(b)`` at every start, inf where the part does not match
   (SAX: outside the threshold; distance: over a covered edge);
2. every start ``a`` where q_l matches is paired with its best q_r match: the
   smallest ``d_r(b)`` over the placements ``b = a + left + k``, ``k`` one of the
   query's middle spans (``mids``: ``scales`` bounds the middle's stretch), whose
   candidate ``a .. b + right`` stays on the motion curve (with ``free``, on one
   uncovered run); equal ones go to the middle nearest its own length;
3. the candidate's ScalingFactor is ``(b - a) / span`` (the paper's formula:
   ``Profile.scales``, reported as each match's scale) and its time map puts q_l
   on ``a..a + left``, the middle on ``a + left..b`` and q_r on ``b..b + right``
   (``Profile.path``; the warp places the artist's keys by it);
4. its distance is the matcher's distance of the whole query with its middle
   stretched against ``p[a : b + right + 1]`` (``whole``): the SSE scale for the
   distance matcher, the z-normalised distance (and MINDIST) for SAX.

Where the paper is silent: every start where q_l matches is a candidate (the
coverage's threshold and ranking then decide among them, as for a whole query),
and q_r's match is the best one within the stretch ``scales`` allows, not any
match.  The paper's ScalingFactor is not the middle's own stretch
``(b - a - left) / middle``: the two agree only when the parts are short; the
time map uses the placement, the report the paper's factor.

Checked in tests/test_matchers_keogh.py against the loops of tests/naive/keogh.py
(``test_distance_keogh_profiles_equal_the_naive_loops``,
``test_sax_keogh_profiles_equal_the_naive_loops``) and on a planted copy with a
stretched middle (``test_keogh_finds_a_planted_copy_with_a_stretched_middle``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from stylize.matchers._keogh_kernel import pair_parts, run_ends
from stylize.motion import MotionCurve
from stylize.queries import KeoghQuery, Profile, Query

__all__ = ["keogh_profiles", "split_keogh"]

#: ``whole(kq, starts, variants) -> (dist, tiebreak or None)`` on the matcher's threshold scale
Whole = Callable[
    [KeoghQuery, NDArray[np.int64], NDArray[np.int64]], tuple[NDArray[np.float64], NDArray | None]
]


def split_keogh(queries: Sequence[Query]) -> tuple[list[int], list[int]]:
    """Indices of the plain queries and of the :class:`~stylize.queries.KeoghQuery` ones."""
    plain, keogh = [], []
    for i, q in enumerate(queries):
        (keogh if isinstance(q, KeoghQuery) else plain).append(i)
    return plain, keogh


def _path(kq: KeoghQuery, starts: NDArray[np.int64], mids: NDArray[np.int64], i: int):
    return kq.time_map(int(starts[i]), int(mids[i]))


def keogh_profiles(
    motion: MotionCurve,
    queries: Sequence[KeoghQuery],
    part_profiles: Callable[[list[Query]], list[Profile]],
    whole: Whole,
    free: NDArray[np.bool_] | None = None,
) -> list[Profile]:
    """One :class:`~stylize.queries.Profile` per Keogh query: a candidate per start where q_l matches.

    ``part_profiles`` is the matcher's own profile function on plain queries (in order);
    ``whole`` the matcher's distance of the candidates (module docstring, steps 1-4).
    A query with no candidate gets an empty profile.
    """
    if not queries:
        return []
    n = motion.n
    if free is not None and np.asarray(free).size == n - 1:
        run_end = run_ends(np.ascontiguousarray(free, dtype=np.bool_), n)
    else:
        run_end = np.full(n, n - 1, dtype=np.int64)
    parts = part_profiles([pq for kq in queries for pq in kq.parts()])
    out = []
    for s, kq in enumerate(queries):
        dl, dr = parts[2 * s].dist, parts[2 * s + 1].dist
        starts, vidx = pair_parts(
            np.ascontiguousarray(dl, dtype=np.float64),
            np.ascontiguousarray(dr, dtype=np.float64),
            kq.left,
            kq.right,
            kq.mids,
            kq.middle,
            run_end,
        )
        mids = kq.mids[vidx]
        ends = starts + kq.left + mids + kq.right
        dist, tie = whole(kq, starts, vidx)
        scales = (kq.left + mids) / kq.span  # (q_r(x1) - q_l(x1)) / q_length
        path = functools.partial(_path, kq, starts, mids)
        out.append(Profile(kq, starts, ends, dist, tie, path, scales.astype(float)))
    return out


def variant_sizes(kq: KeoghQuery) -> NDArray[np.int64]:
    """Samples of each variant of ``kq``: ``left + mids + right + 1``."""
    return (kq.left + kq.mids + kq.right + 1).astype(np.int64)
