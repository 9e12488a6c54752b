"""First approach: distance measurement (paper, "First Approach").

For a query q_s (an example segment, zero-offset, stretched by Keogh's
ScalingFactor) and every start r of the motion curve p,

    d(p(r), q_s) = SSE{ q_s(i) - p(r + i - 1) | i = 1..n(s) }     (paper, eq. for d)

computed exactly for all r at once with the sliding dot product:
``SSE(r) = ||q||^2 + ||p_r||^2 - 2 q . p_r``, the dot products for all
queries of one length by one matrix product with the window matrix (or, for
long lone queries, a batched FFT correlation) and the window norms by
cumulative sums.

Offset ("zero centred to account for translational offset")
    ``offset="mean"`` (default) removes each window's and the segment's mean,
    the least-squares optimal vertical offset, robust to tracker jitter at a
    single frame; ``"start"`` subtracts the first sample of both, the paper's
    literal zero-centred start point; ``"none"`` compares raw values.

Threshold scale
    The profile is ``sqrt(SSE / n(s)) / range(p)``: the RMS deviation per
    frame as a fraction of the channel's range.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from stylize.errors import ToonfaceError
from stylize.matchers import MotionCurve, Profile, Query

Offset = Literal["mean", "start", "none"]
OFFSETS = ("mean", "start", "none")
_BATCH = 256


def sliding_dots(
    p: NDArray[np.float64], qs: Sequence[NDArray[np.float64]], out: NDArray[np.float64] | None = None
) -> list[NDArray[np.float64]]:
    """``q . p[r:r+m]`` for every query ``q`` (length m) and every start r.

    With ``out`` (a zeroed (queries x len(p)) array) the rows are written
    there too, each padded with zeros past its last start.

    Queries of equal length go through one matrix product with the window
    matrix (BLAS; the cheaper way for the short queries of a dictionary);
    long ones with few companions through one batched FFT correlation.
    """
    n = p.size
    rows: list[NDArray[np.float64] | None] = [None] * len(qs)
    by_m: dict[int, list[int]] = {}
    for i, q in enumerate(qs):
        by_m.setdefault(q.size, []).append(i)
    long_ones = []
    for m, idx in by_m.items():
        if m * len(idx) < 4 * np.log2(n) * 8 and m > 64:
            long_ones.extend(idx)
            continue
        win = _windows(p, m)
        d = np.stack([qs[i] for i in idx]) @ win.T
        if out is not None:
            out[idx, : d.shape[1]] = d
        for row, i in enumerate(idx):
            rows[i] = d[row]
    for i, d in zip(long_ones, _fft_dots(p, [qs[i] for i in long_ones]), strict=True):
        rows[i] = d
        if out is not None:
            out[i, : d.size] = d
    return rows  # type: ignore[return-value]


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


def sse_profiles(
    p: NDArray[np.float64],
    qs: Sequence[NDArray[np.float64]],
    dots: Sequence[NDArray[np.float64]],
    offset: Offset,
) -> list[NDArray[np.float64]]:
    """SSE of each query against every window of ``p``, given the sliding dot products.

    All queries at once on a padded (queries x starts) array
    (:func:`sse_matrix`), one row per query.
    """
    if not qs:
        return []
    sse = sse_matrix(p, qs, dots, offset)
    return [sse[i, : p.size - q.size + 1] for i, q in enumerate(qs)]


def sse_matrix(
    p: NDArray[np.float64],
    qs: Sequence[NDArray[np.float64]],
    dots: Sequence[NDArray[np.float64]] | NDArray[np.float64],
    offset: Offset,
) -> NDArray[np.float64]:
    """(queries x starts) SSE array, padded past each query's last start.

    ``dots`` are :func:`sliding_dots`' rows, or its ``out`` array.

    Window sums by cumulative sums, then ``||q||^2 + ||p_r||^2 - 2 q . p_r``
    with the chosen offset removed from both (module docstring).
    """
    n, b = p.size, len(qs)
    m = np.array([q.size for q in qs])
    r = np.arange(n)[None, :]
    valid = r <= (n - m)[:, None]
    end = np.where(valid, r + m[:, None], 0)
    rr = np.where(valid, r, 0)
    csum = np.concatenate([[0.0], np.cumsum(p)])
    csum2 = np.concatenate([[0.0], np.cumsum(p * p)])
    s1 = csum[end] - csum[rr]
    s2 = csum2[end] - csum2[rr]
    if isinstance(dots, np.ndarray):
        dot = dots
    else:
        dot = np.zeros((b, n))
        for i, d in enumerate(dots):
            dot[i, : d.size] = d
    qsum = np.array([q.sum() for q in qs])[:, None]
    qsq = np.array([q @ q for q in qs])[:, None]
    mm = m[:, None].astype(float)
    if offset == "none":
        sse = qsq + s2 - 2 * dot
    elif offset == "mean":
        qm = qsum / mm
        sse = (qsq - qsum * qm) + (s2 - s1 * s1 / mm) - 2 * (dot - qm * s1)
    else:
        q0 = np.array([q[0] for q in qs])[:, None]
        asum = qsum - mm * q0
        asq = qsq - 2 * q0 * qsum + mm * q0 * q0
        pr = p[rr]
        sse = asq + s2 - 2 * pr * s1 + mm * pr * pr - 2 * (dot - q0 * s1 - pr * asum)
    return np.maximum(sse, 0.0)


def profiles(
    motion: MotionCurve, queries: Sequence[Query], *, offset: Offset = "mean", **_: object
) -> list[Profile]:
    """Distance profiles of every query against the motion curve.

    Parameters
    ----------
    motion : MotionCurve
    queries : sequence of Query
    offset : {"mean", "start", "none"}
        How the translational offset is removed (module docstring).

    Returns
    -------
    list of Profile
        ``dist[r] = sqrt(SSE(r) / n(s)) / range(p)`` for each start ``r``.
    """
    if offset not in OFFSETS:
        raise ToonfaceError(f"distance: unknown offset {offset!r} (use {', '.join(OFFSETS)})")
    p = motion.p
    qs = [qq.q for qq in queries]
    out = []
    every = np.arange(2 * p.size)  # starts and ends as views: starts + span = every[span:]
    for b in range(0, len(qs), _BATCH):
        chunk = qs[b : b + _BATCH]
        dots = np.zeros((len(chunk), p.size))
        sliding_dots(p, chunk, dots)
        sse = sse_matrix(p, chunk, dots, offset)
        m = np.array([q.size for q in chunk])
        dist = np.sqrt(sse / m[:, None]) / motion.range  # one sqrt for the whole batch
        for row, qq in enumerate(queries[b : b + _BATCH]):
            size = p.size - qq.m + 1
            out.append(Profile(qq, every[:size], every[qq.span : qq.span + size], dist[row, :size]))
    return out
