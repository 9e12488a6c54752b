"""First approach: distance measurement (paper, "First Approach").

For a query q_s (an example segment, zero-offset, stretched by Keogh's
ScalingFactor) and every start r of the motion curve p,

    d(p(r), q_s) = SSE{ q_s(i) - p(r + i - 1) | i = 1..n(s) }     (paper, eq. for d)

computed exactly for all r at once with the sliding dot product:
``SSE(r) = ||q||^2 + ||p_r||^2 - 2 q . p_r``, the window sums by running
sums.  A compiled loop (:mod:`stylize.matchers._distance_kernel`) sums the
dot products and the SSE; long queries with few companions of their length
take a batched FFT correlation instead, and a query as long as the motion
curve numpy's matrix product (BLAS), both handed to the loop by
:func:`numpy_dots`.

Offset ("zero centred to account for translational offset")
    ``offset="mean"`` (default) removes each window's and the segment's mean,
    the least-squares optimal vertical offset, robust to tracker jitter at a
    single frame; ``"start"`` subtracts the first sample of both, the paper's
    literal zero-centred start point; ``"none"`` compares raw values.

Threshold scale
    The profile is ``sqrt(SSE / n(s)) / range(p)``: the RMS deviation per
    frame as a fraction of the channel's range.

Keogh's scaling (``scaling="keogh"``, a :class:`~stylize.queries.KeoghQuery`)
    q_l and q_r are matched by this profile, each start where q_l matches is
    paired with q_r's best placement and the candidate's distance is the one
    above for the whole query with its middle stretched
    (:mod:`stylize.matchers.keogh`; ``whole_sse`` of its kernel).  Queries of
    both kinds may come in one call.

Guarantees, each checked in tests/test_matchers_distance.py:

- the SSE of every window is the brute-force scan of tests/naive/sse.py to
  1e-8, with the same best window, for each offset, and the coverage's
  match is the brute-force best (``test_fft_profile_equals_brute_force``);
- the profiles are those of the numpy form (tests/naive/sse.py,
  ``numpy_profiles``) to the bit
  (``test_kernel_profiles_equal_the_numpy_form_to_the_bit``);
- with ``free``, a span over a covered edge is inf and every other distance
  is the one without ``free``, to the bit
  (``test_spans_over_covered_edges_are_inf_and_the_rest_unchanged``);
- Keogh's candidates are those of the loops of tests/naive/keogh.py, with and
  without ``free`` (tests/test_matchers_keogh.py,
  ``test_distance_keogh_profiles_equal_the_naive_loops``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from common.errors import ToonfaceError
from stylize.matchers._distance_kernel import OFFSET_CODES, PAIRWISE_MAX, distance_matrix, pairwise_sums
from stylize.matchers._keogh_kernel import whole_sse
from stylize.matchers.keogh import keogh_profiles, split_keogh, variant_sizes
from stylize.motion import MotionCurve
from stylize.params import Params
from stylize.queries import KeoghQuery, Profile, Query

#: the Params fields this matcher reads (stylize.matchers.Matcher); defaults are Params'
PARAMETERS: tuple[str, ...] = ("offset",)
TAKES_FREE = True  # it skips spans over edges the coverage has covered
_D = Params()

Offset = Literal["mean", "start", "none"]
OFFSETS = ("mean", "start", "none")
_BATCH = 256


def _windows(p: NDArray[np.float64], m: int) -> NDArray[np.float64]:
    """Every length-``m`` window of ``p`` as rows: ``sliding_window_view`` without its checks."""
    p = np.ascontiguousarray(p)
    s = p.strides[0]
    return np.ndarray((p.size - m + 1, m), dtype=p.dtype, buffer=p, strides=(s, s))


def _fft_dots(p: NDArray[np.float64], qs: Sequence[NDArray[np.float64]]) -> list[NDArray[np.float64]]:
    n = p.size
    out: list[NDArray[np.float64]] = []
    if not qs:
        return out
    mmax = max(q.size for q in qs)
    nfft = 1 << int(np.ceil(np.log2(n + mmax)))
    pf = np.fft.rfft(p, nfft)
    for b in range(0, len(qs), _BATCH):
        chunk = qs[b : b + _BATCH]
        qa = np.zeros((len(chunk), nfft))
        for i, q in enumerate(chunk):
            qa[i, : q.size] = q
        corr = np.fft.irfft(pf[None, :] * np.conj(np.fft.rfft(qa, nfft, axis=1)), nfft, axis=1)
        for i, q in enumerate(chunk):
            out.append(corr[i, : n - q.size + 1])
    return out


def numpy_dots(
    p: NDArray[np.float64], qs: Sequence[NDArray[np.float64]]
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """The dot products the kernel does not sum itself: ``(given, dots)``.

    ``given[i]`` marks a query whose sliding dot products ``dots[i, :n - m + 1]``
    are computed here: a length ``m > 64`` with fewer than ``32 log2(n) / m``
    queries by one batched FFT correlation of all such queries (:func:`_fft_dots`),
    and a query as long as ``p`` (one window) by numpy's matrix product, which
    takes BLAS there.  The rest are left to :func:`distance_matrix`.
    """
    n = p.size
    given = np.zeros(len(qs), dtype=np.bool_)
    by_m: dict[int, list[int]] = {}
    for i, q in enumerate(qs):
        by_m.setdefault(q.size, []).append(i)
    long_ones, whole = [], []
    for m, idx in by_m.items():
        if m * len(idx) < 4 * np.log2(n) * 8 and m > 64:
            long_ones.extend(idx)
        elif m == n:
            whole = idx
    if not long_ones and not whole:
        return given, np.zeros((0, 0))
    dots = np.zeros((len(qs), n))
    if whole:
        dots[whole, :1] = np.stack([qs[i] for i in whole]) @ _windows(p, n).T
        given[whole] = True
    for i, d in zip(long_ones, _fft_dots(p, [qs[i] for i in long_ones]), strict=True):
        dots[i, : d.size] = d
        given[i] = True
    return given, dots


def profiles(
    motion: MotionCurve,
    queries: Sequence[Query],
    *,
    offset: Offset = _D.offset,  # type: ignore[assignment]
    free: NDArray[np.bool_] | None = None,
) -> list[Profile]:
    """Distance profiles of every query against the motion curve.

    Parameters
    ----------
    motion : MotionCurve
    queries : sequence of Query
    offset : {"mean", "start", "none"}
        How the translational offset is removed (module docstring).
    free : bool array of ``motion.n - 1`` edges, optional
        The edges (sample i to i+1) the greedy coverage has not covered yet.  A
        span over a covered edge cannot be accepted any more (coverage only grows),
        so it is not computed: its distance is ``inf``.  The other distances are
        unchanged.

    Returns
    -------
    list of Profile
        ``dist[r] = sqrt(SSE(r) / n(s)) / range(p)`` for each start ``r``; for a
        :class:`~stylize.queries.KeoghQuery`, one candidate per start where q_l
        matches, with its end, time map and ScalingFactor (:mod:`stylize.matchers.keogh`).
    """
    if offset not in OFFSETS:
        raise ToonfaceError(f"distance: unknown offset {offset!r} (use {', '.join(OFFSETS)})")
    plain, keogh = split_keogh(queries)
    if not keogh:
        return _uniform(motion, queries, offset, free)
    out: list[Profile] = [None] * len(queries)  # type: ignore[list-item]
    for i, pr in zip(plain, _uniform(motion, [queries[i] for i in plain], offset, free), strict=True):
        out[i] = pr
    p = np.ascontiguousarray(motion.p, dtype=float)

    def whole(kq: KeoghQuery, starts: NDArray[np.int64], vidx: NDArray[np.int64]):
        code = OFFSET_CODES[offset]
        return whole_sse(p, kq.flat, kq.first, variant_sizes(kq), starts, vidx, code, motion.range), None

    done = keogh_profiles(
        motion,
        [queries[i] for i in keogh],  # type: ignore[misc]
        lambda parts: _uniform(motion, parts, offset, free),
        whole,
        free,
    )
    for i, pr in zip(keogh, done, strict=True):
        out[i] = pr
    return out


def _uniform(
    motion: MotionCurve, queries: Sequence[Query], offset: str, free: NDArray[np.bool_] | None
) -> list[Profile]:
    """:func:`profiles` of plain queries: every start of each, by the compiled kernel."""
    p = np.ascontiguousarray(motion.p, dtype=float)
    if free is None:
        run_lo, run_hi = np.zeros(1, dtype=np.int64), np.full(1, p.size - 1, dtype=np.int64)
    else:  # runs of free edges a..b-1, i.e. of samples a..b
        d = np.diff(np.concatenate([[0], np.asarray(free, dtype=np.int64), [0]]))
        run_lo, run_hi = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    out = []
    every = np.arange(2 * p.size)  # starts and ends as views: starts + span = every[span:]
    for b in range(0, len(queries), _BATCH):
        chunk = queries[b : b + _BATCH]
        qs = [qq.q for qq in chunk]
        m = np.array([q.size for q in qs], dtype=np.int64)
        flat = np.ascontiguousarray(np.concatenate(qs), dtype=float)
        first = np.cumsum(m) - m
        qsum = pairwise_sums(flat, first, m)
        for i in np.flatnonzero(m > PAIRWISE_MAX):
            qsum[i] = qs[i].sum()
        qsq = np.array([q @ q for q in qs])
        given, dots = numpy_dots(p, qs)
        dist = distance_matrix(
            p, flat, first, m, qsum, qsq, given, dots, OFFSET_CODES[offset], motion.range, run_lo, run_hi
        )
        for row, qq in enumerate(chunk):
            size = p.size - qq.m + 1
            out.append(Profile(qq, every[:size], every[qq.span : qq.span + size], dist[row, :size]))
    return out
