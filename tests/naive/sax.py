"""Textbook SAX (Lin et al. 2003), one window at a time: reference for stylize/matchers/sax.py."""

from __future__ import annotations

import math
from statistics import NormalDist


def breakpoints(a):
    return [NormalDist().inv_cdf(i / a) for i in range(1, a)]


def znorm(x, flat):
    n = len(x)
    mu = sum(x) / n
    sd = math.sqrt(sum((v - mu) ** 2 for v in x) / n)
    if sd < flat:
        return [0.0] * n
    return [(v - mu) / sd for v in x]


def paa(x, w):
    """Lin's PAA for any n: repeat every point w times, then average runs of n."""
    n = len(x)
    up = [v for v in x for _ in range(w)]
    return [sum(up[i * n : (i + 1) * n]) / n for i in range(w)]


def word(x, w, a, flat):
    b = breakpoints(a)
    return [sum(1 for beta in b if v >= beta) for v in paa(znorm(list(x), flat), w)]


def cell(r, c, a):
    b = breakpoints(a)
    if abs(r - c) <= 1:
        return 0.0
    return b[max(r, c) - 1] - b[min(r, c)]


def mindist(wq, wp, n, a):
    w = len(wq)
    return math.sqrt(n / w) * math.sqrt(sum(cell(r, c, a) ** 2 for r, c in zip(wq, wp, strict=True)))


def profile(p, q, w, a, flat, threshold):
    """(dist, tiebreak) lists as stylize.matchers.sax.profiles defines them, by brute force."""
    m = len(q)
    wq = word(q, w, a, flat)
    zq = znorm(list(q), flat)
    dist, tie = [], []
    for r in range(len(p) - m + 1):
        win = list(p[r : r + m])
        md = mindist(wq, word(win, w, a, flat), m, a) / math.sqrt(m)
        zw = znorm(win, flat)
        ed = math.sqrt(sum((x - y) ** 2 for x, y in zip(zw, zq, strict=True)) / m)
        dist.append(ed if ed <= threshold else math.inf)
        tie.append(md)
    return dist, tie
