"""Compiled loops of :mod:`stylize.matchers.keogh`: pairing q_l with q_r, and the whole candidates' distances.

:func:`pair_parts` is step 2 of :mod:`stylize.matchers.keogh` (each left match's best right
match); :func:`whole_sse` and :func:`whole_sax` are the distance matcher's and the SAX
matcher's distance of each candidate (the whole query with its middle stretched against
its window), each computed directly, one candidate at a time.  All three are checked
against the loops of ``tests/naive/keogh.py``
(``tests/test_matchers_keogh.py::test_distance_keogh_profiles_equal_the_naive_loops``,
``::test_sax_keogh_profiles_equal_the_naive_loops``).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from stylize.matchers._sax_kernel import _paa_word


@numba.njit(cache=True)
def run_ends(free: NDArray[np.bool_], n: int) -> NDArray[np.int64]:
    """Per sample ``a``, the last sample ``e`` with every edge ``a..e-1`` uncovered (``a`` if none)."""
    out = np.empty(n, dtype=np.int64)
    out[n - 1] = n - 1
    for a in range(n - 2, -1, -1):
        out[a] = out[a + 1] if free[a] else a
    return out


@numba.njit(cache=True)
def pair_parts(
    dl: NDArray[np.float64],
    dr: NDArray[np.float64],
    left: int,
    right: int,
    mids: NDArray[np.int64],
    middle: int,
    run_end: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(starts, variants): every start ``a`` where q_l matches, with the variant of its best q_r match.

    ``dl[a]`` / ``dr[b]`` are q_l's / q_r's distances at start a / b (inf: no match).  The
    right part of variant ``v`` starts at ``b = a + left + mids[v]``; it must end by
    ``run_end[a]``.  The smallest ``dr[b]`` wins; equal ones go to the middle nearest its own
    length ``middle``, then to the shorter.
    """
    na = dl.size
    starts = np.empty(na, dtype=np.int64)
    vidx = np.empty(na, dtype=np.int64)
    cnt = 0
    for a in range(na):
        if not dl[a] < np.inf:
            continue
        best = np.inf
        bv = -1
        for v in range(mids.size):
            b = a + left + mids[v]
            if b + right > run_end[a]:
                break  # mids increase: every later variant ends later still
            d = dr[b]
            if d < best or (d == best and bv >= 0 and abs(mids[v] - middle) < abs(mids[bv] - middle)):
                best = d
                bv = v
        if bv >= 0:
            starts[cnt] = a
            vidx[cnt] = bv
            cnt += 1
    return starts[:cnt], vidx[:cnt]


@numba.njit(cache=True)
def whole_sse(
    p: NDArray[np.float64],
    flat: NDArray[np.float64],
    first: NDArray[np.int64],
    sizes: NDArray[np.int64],
    starts: NDArray[np.int64],
    vidx: NDArray[np.int64],
    offset: int,
    scale: float,
) -> NDArray[np.float64]:
    """``sqrt(SSE / m) / scale`` of variant ``vidx[c]`` (``flat[first[v]:first[v] + sizes[v]]``)
    against ``p[starts[c]:starts[c] + m]``, the offset removed as the distance matcher does
    (``OFFSET_CODES``: 0 none, 1 each side's mean, 2 each side's first sample)."""
    out = np.empty(starts.size)
    for c in range(starts.size):
        v = vidx[c]
        m = sizes[v]
        f = first[v]
        a = starts[c]
        qm = 0.0
        wm = 0.0
        if offset == 1:
            for i in range(m):
                qm += flat[f + i]
                wm += p[a + i]
            qm /= m
            wm /= m
        elif offset == 2:
            qm = flat[f]
            wm = p[a]
        s = 0.0
        for i in range(m):
            d = (flat[f + i] - qm) - (p[a + i] - wm)
            s += d * d
        out[c] = math.sqrt(s / m) / scale
    return out


@numba.njit(cache=True, error_model="numpy")
def _znorm(x: NDArray[np.float64], flat: float, out: NDArray[np.float64]) -> None:
    """Zero mean, unit population deviation into ``out``; zeros if the deviation is below ``flat``."""
    m = x.size
    mu = 0.0
    for i in range(m):
        mu += x[i]
    mu /= m
    var = 0.0
    for i in range(m):
        var += (x[i] - mu) * (x[i] - mu)
    sd = math.sqrt(var / m)
    for i in range(m):
        out[i] = 0.0 if sd < flat else (x[i] - mu) / sd


@numba.njit(cache=True, error_model="numpy")
def whole_sax(
    p: NDArray[np.float64],
    flat: NDArray[np.float64],
    first: NDArray[np.int64],
    sizes: NDArray[np.int64],
    starts: NDArray[np.int64],
    vidx: NDArray[np.int64],
    w: int,
    bp: NDArray[np.float64],
    sq_table: NDArray[np.float64],
    flat_sd: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(exact, mindist) per candidate, both per sample: the z-normalised Euclidean distance of
    variant ``vidx[c]`` and its window at ``starts[c]``, and the MINDIST of their SAX words
    (``sqrt(m / w) sqrt(sum dist^2) / sqrt(m)``, ``sq_table`` the SAX table squared)."""
    big = 1
    for v in range(sizes.size):
        big = max(big, sizes[v])
    zq = np.empty(big)
    zw = np.empty(big)
    wq = np.empty(w, dtype=np.int64)
    ww = np.empty(w, dtype=np.int64)
    exact = np.empty(starts.size)
    md = np.empty(starts.size)
    for c in range(starts.size):
        v = vidx[c]
        m = sizes[v]
        f = first[v]
        a = starts[c]
        _znorm(flat[f : f + m], flat_sd, zq[:m])
        _znorm(p[a : a + m], flat_sd, zw[:m])
        s = 0.0
        for i in range(m):
            d = zw[i] - zq[i]
            s += d * d
        exact[c] = math.sqrt(s / m)
        _paa_word(zq, m, w, bp, wq)
        _paa_word(zw, m, w, bp, ww)
        t = 0.0
        for k in range(w):
            t += sq_table[wq[k], ww[k]]
        md[c] = math.sqrt(m / w) * math.sqrt(t) / math.sqrt(m)
    return exact, md
