"""Compiled kernel of the SAX matcher: every query of a call against every window in one loop.

:func:`sax_profiles` replaces the numpy steps of :func:`stylize.matchers.sax.profiles_numpy`
(per query length a dozen small numpy calls: the query z-normalisation and PAA words, the
windows' words, the MINDIST gather, the exact distances of the windows MINDIST lets through)
with one loop over query lengths, queries and windows.  It does the same IEEE operations on
the same values in the same order, so distances and MINDISTs are those of the numpy form to
the bit:

- sums that numpy reduces (the queries' means and deviations, ``_mean_std_rows``; MINDIST's
  sum over cells from 8 cells on; the exact distance's sum over samples; the squared norm of
  a z-normalised query) are added by numpy's pairwise summation, :func:`pairwise_sum`;
- running sums (``np.cumsum``: the windows' means, deviations and PAA cells, the queries'
  PAA cells) are added one by one from the first sample;
- a dot product of the matrix-product path (``ZQ @ win.T``: numpy's own loop, the strided
  window matrix is not BLAS-able) is summed term by term from zero; the caller keeps numpy
  for the only BLAS case, a length with a single window;
- symbols are ``np.searchsorted(breakpoints, v, side="right")``: how many breakpoints are
  not above ``v``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

PAIRWISE_MAX = 8192  # numpy may sum longer rows in buffer-sized pieces: not mirrored here


# One explicit signature: numba crashes loading a cached recursive function compiled for
# several argument types (a literal 0 and an int64 ``lo`` make two).
@numba.njit("float64(float64[::1], int64, int64)", cache=True)
def pairwise_sum(a: NDArray[np.float64], lo: int, n: int) -> float:
    """``np.add.reduce(a[lo:lo+n])`` by numpy's pairwise summation, in its order of additions.

    Below 8 terms one by one from zero; up to 128, 8 partial sums over blocks of 8, combined
    as ``((r0+r1)+(r2+r3))+((r4+r5)+(r6+r7))``, then the rest one by one; above, the sums of
    two halves (the first a multiple of 8 terms).  Exact for ``n <= PAIRWISE_MAX``.
    """
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    if n <= 128:
        r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
        r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
        i = 8
        stop = n - n % 8
        while i < stop:
            j = lo + i
            r0 += a[j]
            r1 += a[j + 1]
            r2 += a[j + 2]
            r3 += a[j + 3]
            r4 += a[j + 4]
            r5 += a[j + 5]
            r6 += a[j + 6]
            r7 += a[j + 7]
            i += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            res += a[lo + i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return pairwise_sum(a, lo, n2) + pairwise_sum(a, lo + n2, n - n2)


@numba.njit(cache=True)
def _symbol(v: float, bp: NDArray[np.float64]) -> int:
    """``np.searchsorted(bp, v, side="right")``: how many breakpoints are not above ``v``.

    (A NaN counts as above every breakpoint, where numpy sorts it.)
    """
    k = 0
    for b in range(bp.size):
        k += 0 if v < bp[b] else 1
    return k


@numba.njit(cache=True)
def _window_words(
    p: NDArray[np.float64],
    c: NDArray[np.float64],
    c2: NDArray[np.float64],
    m: int,
    w: int,
    bp: NDArray[np.float64],
    flat: float,
    words: NDArray[np.int64],
    mean: NDArray[np.float64],
    sd: NDArray[np.float64],
    cum: NDArray[np.float64],
) -> None:
    """SAX words, means and deviations of every length-``m`` window (``sax.window_words_many``).

    ``c``, ``c2`` are the running sums of ``p`` and ``p * p`` from zero (length ``n + 1``);
    window ``r``'s word goes to ``words[:, r]``; ``cum`` (``(w + 1) x n``) is scratch.
    Each step is one loop over the windows (SIMD across windows).
    """
    n = p.size
    nwin = n - m + 1
    step = m / w
    scale = w / m
    for r in range(nwin):
        mu = (c[r + m] - c[r]) / m
        var = (c2[r + m] - c2[r]) / m - mu * mu
        mean[r] = mu
        sd[r] = math.sqrt(var if var >= 0.0 else 0.0)  # np.maximum(var, 0.0)
    for k in range(w + 1):
        at = k * step
        for r in range(nwin):
            pos = r + at
            j = min(math.floor(pos), n - 1)
            cum[k, r] = c[j] + (pos - j) * p[j]
    for k in range(w):
        for r in range(nwin):
            s = sd[r]
            v = 0.0 if s < flat else ((cum[k + 1, r] - cum[k, r]) * scale - mean[r]) / s
            words[k, r] = _symbol(v, bp)


@numba.njit(cache=True)
def _query_word(
    q: NDArray[np.float64],
    m: int,
    w: int,
    bp: NDArray[np.float64],
    flat: float,
    zq: NDArray[np.float64],
    word: NDArray[np.int64],
) -> None:
    """z-normalise one query into ``zq`` and write its SAX word (``_mean_std_rows``, ``paa_rows``)."""
    mu = pairwise_sum(q, 0, m) / m
    for k in range(m):
        d = q[k] - mu
        zq[k] = d * d
    s = math.sqrt(pairwise_sum(zq, 0, m) / m)
    for k in range(m):
        zq[k] = 0.0 if s < flat else (q[k] - mu) / s
    # running sum of zq with a leading zero, read at the PAA cell edges
    c = np.empty(m + 1)
    c[0] = 0.0
    c[1] = zq[0]
    for k in range(1, m):
        c[k + 1] = c[k] + zq[k]
    step = m / w
    scale = w / m
    prev = 0.0
    for k in range(w + 1):
        pos = k * step
        j = min(math.floor(pos), m - 1)
        cum = c[j] + (pos - j) * zq[j]
        if k:
            word[k - 1] = _symbol((cum - prev) * scale, bp)
        prev = cum


@numba.njit(cache=True)
def sax_profiles(
    p: NDArray[np.float64],
    qflat: NDArray[np.float64],
    first: NDArray[np.int64],
    group_start: NDArray[np.int64],
    group_m: NDArray[np.int64],
    w: int,
    bp: NDArray[np.float64],
    sq_table: NDArray[np.float64],
    flat: float,
    threshold: float,
    dense: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(queries x starts) exact distances and MINDISTs, both per sample, padded past each last start.

    Query row ``i`` is ``qflat[first[i]:first[i]+m]``; rows ``group_start[g]`` to
    ``group_start[g+1]`` share the length ``m = group_m[g]`` (``2 <= m < p.size``, ``m <=
    PAIRWISE_MAX``).  ``sq_table`` is the SAX table squared, ``flat`` the deviation below
    which a curve is not normalised, ``dense`` :data:`stylize.matchers.sax.DENSE`.  Returns
    ``(dist, tiebreak)`` as :func:`stylize.matchers.sax.profiles` defines them; entries past
    a row's last start are left unset.
    """
    n = p.size
    c = np.empty(n + 1)
    c2 = np.empty(n + 1)
    c[0] = 0.0
    c2[0] = 0.0
    c[1] = p[0]
    c2[1] = p[0] * p[0]
    for i in range(1, n):
        c[i + 1] = c[i] + p[i]
        c2[i + 1] = c2[i] + p[i] * p[i]
    nq = first.size
    dist = np.empty((nq, n))
    tie = np.empty((nq, n))
    zq = np.empty(qflat.size)
    qwords = np.empty((nq, w), dtype=np.int64)
    words = np.empty((w, n), dtype=np.int64)
    cum = np.empty((w + 1, n))
    mean = np.empty(n)
    sd = np.empty(n)
    cells = np.empty(max(w, n))
    acc = np.empty(n)
    for g in range(group_m.size):
        m = group_m[g]
        lo, hi = group_start[g], group_start[g + 1]
        nwin = n - m + 1
        _window_words(p, c, c2, m, w, bp, flat, words, mean, sd, cum)
        for i in range(lo, hi):
            f = first[i]
            _query_word(qflat[f : f + m], m, w, bp, flat, zq[f : f + m], qwords[i])
        # MINDIST / sqrt(m): sqrt(m / w) * sqrt(sum_k dist(q_k, p_k)^2) / sqrt(m)
        root_mw, root_m = math.sqrt(m / w), math.sqrt(m)
        n_pass = 0
        for i in range(lo, hi):
            if w < 8:  # numpy adds fewer than 8 cells one by one: cell k for all windows in turn
                for r in range(nwin):
                    acc[r] = 0.0
                for k in range(w):
                    row = sq_table[qwords[i, k]]
                    for r in range(nwin):
                        acc[r] += row[words[k, r]]
            else:
                for r in range(nwin):
                    for k in range(w):
                        cells[k] = sq_table[qwords[i, k], words[k, r]]
                    acc[r] = pairwise_sum(cells, 0, w)
            for r in range(nwin):
                md = root_mw * math.sqrt(acc[r]) / root_m
                tie[i, r] = md
                n_pass += 1 if md <= threshold else 0
        if n_pass and n_pass < dense * ((hi - lo) * nwin):
            # few windows pass: the exact z-normalised distance of those only
            for i in range(lo, hi):
                f = first[i]
                for r in range(nwin):
                    if not tie[i, r] <= threshold:
                        dist[i, r] = np.inf
                        continue
                    mu, s = mean[r], sd[r]
                    fl = s < flat
                    for k in range(m):
                        zw = 0.0 if fl else (p[r + k] - mu) / s
                        d = zw - zq[f + k]
                        cells[k] = d * d
                    ed = math.sqrt(pairwise_sum(cells, 0, m) / m)
                    dist[i, r] = ed if ed <= threshold else np.inf
        elif n_pass:
            # most pass: ||zq||^2 + ||zw||^2 - 2 zq . p_r / sd_r (sum(zq) = 0 removes the mean)
            for i in range(lo, hi):
                f = first[i]
                for k in range(m):
                    cells[k] = zq[f + k] * zq[f + k]
                zq2 = pairwise_sum(cells, 0, m)
                # every window's dot product at once, term k for all windows in turn: each
                # window's terms are still added one by one from zero (SIMD across windows)
                for r in range(nwin):
                    acc[r] = 0.0
                for k in range(m):
                    z = zq[f + k]
                    for r in range(nwin):
                        acc[r] += z * p[r + k]
                for r in range(nwin):
                    fl = sd[r] < flat
                    dot = 0.0 if fl else acc[r] / sd[r]
                    zw2 = 0.0 if fl else float(m)
                    v = zq2 + zw2 - 2 * dot
                    ed = math.sqrt((v if v >= 0.0 else 0.0) / m)  # np.maximum(v, 0.0)
                    dist[i, r] = ed if tie[i, r] <= threshold and ed <= threshold else np.inf
        else:
            for i in range(lo, hi):
                for r in range(nwin):
                    dist[i, r] = np.inf
    return dist, tie
