"""Brute-force SSE subsequence search with uniform scaling (reference for distance.py)."""

from __future__ import annotations

import numpy as np


def sse_scan(p, q, offset="mean"):
    """SSE of q against every window of p, one window at a time (paper's d(p(r), q_s))."""
    p = [float(x) for x in p]
    q = [float(x) for x in q]
    m = len(q)
    out = []
    for r in range(len(p) - m + 1):
        w = p[r : r + m]
        if offset == "mean":
            qm, wm = sum(q) / m, sum(w) / m
            a = [x - qm for x in q]
            b = [x - wm for x in w]
        elif offset == "start":
            a = [x - q[0] for x in q]
            b = [x - w[0] for x in w]
        else:
            a, b = q, w
        out.append(sum((x - y) ** 2 for x, y in zip(a, b, strict=True)))
    return np.array(out)


def best_match(p, queries, offset="mean"):
    """(query index, start, sse / n) of the smallest mean squared error over all queries and windows."""
    best = (None, None, float("inf"))
    for i, q in enumerate(queries):
        for r, e in enumerate(sse_scan(p, q, offset)):
            if e / len(q) < best[2]:
                best = (i, r, e / len(q))
    return best


def numpy_profiles(p, qs, offset="mean"):
    """The distance matcher's numpy form before its compiled kernel: ``sqrt(SSE / m) / range`` rows.

    One product of the stacked queries of each length with the strided window matrix (numpy's
    own loop, or BLAS for a single window), the FFT correlation for long lone queries as in
    :func:`stylize.matchers.distance.numpy_dots`, window sums by cumulative sums.
    """
    from stylize.matchers.distance import _fft_dots, _windows

    p = np.asarray(p, float)
    n = p.size
    dot = np.zeros((len(qs), n))
    by_m = {}
    for i, q in enumerate(qs):
        by_m.setdefault(q.size, []).append(i)
    long_ones = []
    for m, idx in by_m.items():
        if m * len(idx) < 4 * np.log2(n) * 8 and m > 64:
            long_ones.extend(idx)
            continue
        d = np.stack([qs[i] for i in idx]) @ _windows(p, m).T
        dot[idx, : d.shape[1]] = d
    for i, d in zip(long_ones, _fft_dots(p, [qs[i] for i in long_ones]), strict=True):
        dot[i, : d.size] = d
    m = np.array([q.size for q in qs])
    r = np.arange(n)[None, :]
    valid = r <= (n - m)[:, None]
    end = np.where(valid, r + m[:, None], 0)
    rr = np.where(valid, r, 0)
    csum = np.concatenate([[0.0], np.cumsum(p)])
    csum2 = np.concatenate([[0.0], np.cumsum(p * p)])
    s1 = csum[end] - csum[rr]
    s2 = csum2[end] - csum2[rr]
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
    dist = np.sqrt(np.maximum(sse, 0.0) / mm) / max(float(np.ptp(p)), 1e-6)
    return [dist[i, : n - q.size + 1] for i, q in enumerate(qs)]
