"""First approach: distance measurement (paper, "First Approach").

For a query q_s (an example segment, zero-offset, stretched by Keogh's
ScalingFactor) and every start r of the motion curve p,

    d(p(r), q_s) = SSE{ q_s(i) - p(r + i - 1) | i = 1..n(s) }     (paper, eq. for d)

computed exactly for all r at once with the sliding dot product:
``SSE(r) = ||q||^2 + ||p_r||^2 - 2 q . p_r``, the dot products for every
query by one batched FFT correlation and the window norms by cumulative sums.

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


def sliding_dots(p: NDArray[np.float64], qs: Sequence[NDArray[np.float64]]) -> list[NDArray[np.float64]]:
    """``q . p[r:r+m]`` for every query ``q`` (length m) and every start r, by FFT."""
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


def sse_profile(
    p: NDArray[np.float64],
    q: NDArray[np.float64],
    dot: NDArray[np.float64],
    csum: NDArray[np.float64],
    csum2: NDArray[np.float64],
    offset: Offset,
) -> NDArray[np.float64]:
    """SSE of ``q`` against every window of ``p`` given the sliding dot product ``dot``."""
    m = q.size
    s1 = csum[m:] - csum[:-m]  # window sums
    s2 = csum2[m:] - csum2[:-m]
    if offset == "none":
        sse = q @ q + s2 - 2 * dot
    elif offset == "mean":
        qc = q - q.mean()
        sse = qc @ qc + (s2 - s1 * s1 / m) - 2 * (dot - q.mean() * s1)
    else:
        a = q - q[0]
        pr = p[: p.size - m + 1]
        sse = a @ a + s2 - 2 * pr * s1 + m * pr * pr - 2 * (dot - q[0] * s1 - pr * a.sum())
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
    csum = np.concatenate([[0.0], np.cumsum(p)])
    csum2 = np.concatenate([[0.0], np.cumsum(p * p)])
    dots = sliding_dots(p, [qq.q for qq in queries])
    out = []
    for qq, dot in zip(queries, dots, strict=True):
        sse = sse_profile(p, qq.q, dot, csum, csum2, offset)
        starts = np.arange(sse.size)
        out.append(Profile(qq, starts, starts + qq.span, np.sqrt(sse / qq.m) / motion.range))
    return out
