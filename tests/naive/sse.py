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
