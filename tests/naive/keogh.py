"""Keogh's scaling by plain loops: reference for stylize/matchers/keogh.py (distance and SAX).

For a KeoghQuery ``kq`` (the segment split into q_l, q_m, q_r and the stretched variants it
may take) and a motion curve p: every start a where q_l matches, the best q_r match b among
the placements a + left + k (k in kq.mids; smallest part distance, then the middle nearest
its own length, then the shorter), and the whole variant's distance at a.  Each distance is
computed here one window at a time (tests/naive/sse.py, tests/naive/sax.py).
"""

from __future__ import annotations

import math

import numpy as np

from tests.naive import sax as naive_sax
from tests.naive.sse import sse_scan


def _rms(p, q, r, offset, rng):
    return math.sqrt(float(sse_scan(p[r : r + len(q)], q, offset)[0]) / len(q)) / rng


def _pair(n, kq, left_d, right_d, free):
    """[(a, variant, b)] by the rule above; ``left_d(a)`` / ``right_d(b)`` are the parts' distances."""
    L, R, S = kq.left, kq.right, kq.span
    middle = S - L - R
    out = []
    for a in range(n - L):
        if not left_d(a) < math.inf:
            continue
        best = None
        for v, k in enumerate(int(x) for x in kq.mids):
            b = a + L + k
            if b + R > n - 1:
                continue
            if free is not None and not all(free[a : b + R]):
                continue
            d = right_d(b)
            key = (d, abs(k - middle), k)
            if d < math.inf and (best is None or key < best[0]):
                best = (key, v, b)
        if best is not None:
            out.append((a, best[1], best[2]))
    return out


def distance_candidates(p, kq, offset="mean", free=None):
    """[(start, end, dist, scale, variant)] of the distance matcher's Keogh profile of ``kq``."""
    p = [float(x) for x in p]
    n = len(p)
    rng = max(max(p) - min(p), 1e-6)
    ql, qr = list(kq.q[: kq.left + 1]), list(kq.q[kq.span - kq.right :])

    def part(q):
        def d(r):
            if free is not None and not all(free[r : r + len(q) - 1]):
                return math.inf
            return _rms(p, q, r, offset, rng)

        return d

    out = []
    for a, v, b in _pair(n, kq, part(ql), part(qr), free):
        whole = list(kq.variant(v))
        out.append((a, b + kq.right, _rms(p, whole, a, offset, rng), (b - a) / kq.span, v))
    return out


def sax_candidates(p, kq, w, a_size, threshold, rank="exact"):
    """[(start, end, dist, tiebreak, scale, variant)] of the SAX matcher's Keogh profile of ``kq``.

    A part of fewer than ``w`` samples gets one PAA cell per sample.  ``rank`` "exact": dist is
    the exact z-normalised distance per sample, tiebreak MINDIST per sample; "mindist" the other
    way round; dist is inf unless both are within ``threshold``.
    """
    p = [float(x) for x in p]
    n = len(p)
    flat = 0.01 * max(max(p) - min(p), 1e-6)

    def measures(q, r):
        m = len(q)
        win = p[r : r + m]
        wq = min(w, m)
        md = naive_sax.mindist(
            naive_sax.word(q, wq, a_size, flat), naive_sax.word(win, wq, a_size, flat), m, a_size
        ) / math.sqrt(m)
        zq, zw = naive_sax.znorm(list(q), flat), naive_sax.znorm(win, flat)
        ed = math.sqrt(sum((x - y) ** 2 for x, y in zip(zq, zw, strict=True)) / m)
        return ed, md

    def part(q):
        def d(r):
            ed, md = measures(q, r)
            if not (ed <= threshold and md <= threshold):
                return math.inf
            return ed if rank == "exact" else md

        return d

    ql, qr = list(kq.q[: kq.left + 1]), list(kq.q[kq.span - kq.right :])
    out = []
    for a, v, b in _pair(n, kq, part(ql), part(qr), None):
        ed, md = measures(list(kq.variant(v)), a)
        ok = ed <= threshold and md <= threshold
        d, t = (ed, md) if rank == "exact" else (md, ed)
        out.append((a, b + kq.right, d if ok else math.inf, t, (b - a) / kq.span, v))
    return out


def variant_times(kq, k):
    """Example times (from the segment's start) of the whole query with its middle on ``k`` frames."""
    S, L, R = kq.span, kq.left, kq.right
    middle = S - L - R
    d = kq.segment.duration / S
    u = [float(i) for i in range(L + 1)]
    u += [L + j * (middle / k) for j in range(1, k + 1)]
    u += [float(S - R + j) for j in range(1, R + 1)]
    return np.array(u) * d
