"""Compiled kernel of the SAX matcher: every query of a call against every window in one loop.

:func:`sax_profiles` computes in one loop over query lengths, queries and windows what
:func:`stylize.matchers.sax.profiles_numpy` computes in a dozen small numpy calls per query
length (the query z-normalisation and PAA words, the windows' words, the MINDIST gather, the
exact distances of the windows MINDIST lets through).  It does the same IEEE operations on
the same values in the same order, so distances and MINDISTs are those of the numpy form to
the bit (tests/test_matchers_sax.py::test_compiled_profiles_equal_the_numpy_form_to_the_bit
and ``..._on_a_strided_motion_curve``):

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

Every function is compiled with ``error_model="numpy"``: a float division by zero gives
inf/nan as in numpy instead of raising, so no division is checked and the loops over
windows vectorise.  (No zero divisor's result is used: a flat window's or query's
deviation is never divided by.)
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from stylize._pairwise import pairwise_sum


@numba.njit(cache=True, error_model="numpy")
def _symbol(v: float, bp: NDArray[np.float64]) -> int:
    """``np.searchsorted(bp, v, side="right")``: how many breakpoints are not above ``v``.

    (A NaN counts as above every breakpoint, where numpy sorts it.)
    """
    k = 0
    for b in range(bp.size):
        k += 0 if v < bp[b] else 1
    return k


@numba.njit(cache=True, error_model="numpy")
def _paa_word(
    z: NDArray[np.float64], m: int, w: int, bp: NDArray[np.float64], word: NDArray[np.int64]
) -> None:
    """The SAX word of ``z[:m]`` (z-normalised) into ``word``: PAA of ``w`` equal fractional cells
    (``sax_words.paa_rows`` of one row: its running sum read at the cell edges), then symbols."""
    # running sum of z with a leading zero, read at the PAA cell edges
    c = np.empty(m + 1)
    c[0] = 0.0
    c[1] = z[0]
    for k in range(1, m):
        c[k + 1] = c[k] + z[k]
    step = m / w
    scale = w / m
    prev = 0.0
    for k in range(w + 1):
        pos = k * step
        j = min(math.floor(pos), m - 1)
        cum = c[j] + (pos - j) * z[j]
        if k:
            word[k - 1] = _symbol((cum - prev) * scale, bp)
        prev = cum


@numba.njit(cache=True, error_model="numpy")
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
    z: NDArray[np.float64],
) -> None:
    """SAX words, means and deviations of every length-``m`` window (``sax_words.window_words_many``).

    ``c``, ``c2`` are the running sums of ``p`` and ``p * p`` from zero (length ``n + 1``);
    window ``r``'s word goes to ``words[:, r]``; ``cum`` (``(w + 1) x n``) and ``z`` (``n``)
    are scratch.  Each step is one loop over the windows (SIMD across windows).
    """
    n = p.size
    nwin = n - m + 1
    step = m / w
    scale = w / m
    for r in range(nwin):
        mean[r] = (c[r + m] - c[r]) / m
    for r in range(nwin):
        mu = mean[r]
        var = (c2[r + m] - c2[r]) / m - mu * mu
        sd[r] = var if var >= 0.0 else 0.0  # np.maximum(var, 0.0)
    for r in range(nwin):
        sd[r] = math.sqrt(sd[r])
    for k in range(w + 1):
        at = k * step
        ck = cum[k]
        for r in range(nwin):
            pos = r + at
            j = min(math.floor(pos), n - 1)
            ck[r] = c[j] + (pos - j) * p[j]
    for k in range(w):
        lo, hi = cum[k], cum[k + 1]
        for r in range(nwin):
            s = sd[r]
            z[r] = 0.0 if s < flat else ((hi[r] - lo[r]) * scale - mean[r]) / s
        # the symbol: how many breakpoints are not above z (np.searchsorted, side="right")
        wk = words[k]
        for r in range(nwin):
            wk[r] = 0
        for b in range(bp.size):
            beta = bp[b]
            for r in range(nwin):
                wk[r] += 0 if z[r] < beta else 1


@numba.njit(cache=True, error_model="numpy")
def _query_word(
    q: NDArray[np.float64],
    m: int,
    w: int,
    bp: NDArray[np.float64],
    flat: float,
    zq: NDArray[np.float64],
    word: NDArray[np.int64],
) -> None:
    """z-normalise one query into ``zq`` and write its SAX word.

    (``sax_words._mean_std_rows`` and ``sax_words.paa_rows`` of one row.)
    """
    mu = pairwise_sum(q, 0, m) / m
    for k in range(m):
        d = q[k] - mu
        zq[k] = d * d
    s = math.sqrt(pairwise_sum(zq, 0, m) / m)
    for k in range(m):
        zq[k] = 0.0 if s < flat else (q[k] - mu) / s
    _paa_word(zq, m, w, bp, word)


@numba.njit(cache=True, error_model="numpy")
def _mindists(
    qword: NDArray[np.int64],
    words: NDArray[np.int64],
    nwin: int,
    m: int,
    sq_table: NDArray[np.float64],
    threshold: float,
    acc: NDArray[np.float64],
    cells: NDArray[np.float64],
    out: NDArray[np.float64],
) -> int:
    """``MINDIST / sqrt(m)`` of one query word against the first ``nwin`` window words into ``out``.

    ``sqrt(m / w) * sqrt(sum_k dist(q_k, p_k)^2) / sqrt(m)`` (``sax_words._mindists``); returns how
    many are within ``threshold``.  ``acc`` and ``cells`` are scratch.
    """
    w = qword.size
    if w < 8:  # numpy adds fewer than 8 cells one by one: cell k of every window in turn
        for r in range(nwin):
            acc[r] = 0.0
        for k in range(w):
            row = sq_table[qword[k]]
            wk = words[k]
            for r in range(nwin):
                acc[r] += row[wk[r]]
    else:
        for r in range(nwin):
            for k in range(w):
                cells[k] = sq_table[qword[k], words[k, r]]
            acc[r] = pairwise_sum(cells, 0, w)
    root_mw, root_m = math.sqrt(m / w), math.sqrt(m)
    n_pass = 0
    for r in range(nwin):
        md = root_mw * math.sqrt(acc[r]) / root_m
        out[r] = md
        n_pass += 1 if md <= threshold else 0
    return n_pass


@numba.njit(cache=True, error_model="numpy")
def _window_dots(z: NDArray[np.float64], p: NDArray[np.float64], nwin: int, acc: NDArray[np.float64]) -> None:
    """``acc[r] = z . p[r:r+m]`` for the first ``nwin`` windows.

    Each window's terms are added one by one from zero, term ``k`` of every window in turn
    (SIMD across windows), four terms per pass over the windows.
    """
    m = z.size
    for r in range(nwin):
        acc[r] = 0.0
    k = 0
    while k + 4 <= m:
        z0, z1, z2, z3 = z[k], z[k + 1], z[k + 2], z[k + 3]
        for r in range(nwin):
            b = r + k
            acc[r] = (((acc[r] + z0 * p[b]) + z1 * p[b + 1]) + z2 * p[b + 2]) + z3 * p[b + 3]
        k += 4
    while k < m:
        zk = z[k]
        for r in range(nwin):
            acc[r] += zk * p[r + k]
        k += 1


@numba.njit(cache=True, error_model="numpy")
def _exact_few(
    zq: NDArray[np.float64],
    p: NDArray[np.float64],
    mean: NDArray[np.float64],
    sd: NDArray[np.float64],
    flat: float,
    threshold: float,
    md: NDArray[np.float64],
    cells: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """Exact distances where few windows pass MINDIST: ``sqrt(sum((zw - zq)^2) / m)``, those only.

    ``md`` are the query's MINDISTs (one per window); a window whose MINDIST or distance is
    above ``threshold`` gets inf.  ``cells`` is scratch.
    """
    m = zq.size
    for r in range(md.size):
        if not md[r] <= threshold:
            out[r] = np.inf
            continue
        mu, s = mean[r], sd[r]
        fl = s < flat
        for k in range(m):
            zw = 0.0 if fl else (p[r + k] - mu) / s
            d = zw - zq[k]
            cells[k] = d * d
        ed = math.sqrt(pairwise_sum(cells, 0, m) / m)
        out[r] = ed if ed <= threshold else np.inf


@numba.njit(cache=True, error_model="numpy")
def _exact_most(
    zq: NDArray[np.float64],
    p: NDArray[np.float64],
    sd: NDArray[np.float64],
    flat: float,
    threshold: float,
    md: NDArray[np.float64],
    acc: NDArray[np.float64],
    cells: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """Exact distances where most windows pass MINDIST, every window by its dot product.

    ``sqrt(max(||zq||^2 + ||zw||^2 - 2 zq . p_r / sd_r, 0) / m)`` (``sum(zq) = 0`` removes
    the window mean), numpy's matrix-product form; inf where the MINDIST ``md`` or the
    distance is above ``threshold``.  ``acc`` and ``cells`` are scratch.
    """
    m = zq.size
    nwin = md.size
    for k in range(m):
        cells[k] = zq[k] * zq[k]
    zq2 = pairwise_sum(cells, 0, m)
    _window_dots(zq, p, nwin, acc)
    for r in range(nwin):
        s = sd[r]
        fl = s < flat
        dot = 0.0 if fl else acc[r] / s
        zw2 = 0.0 if fl else float(m)
        v = zq2 + zw2 - 2 * dot
        ed = math.sqrt((v if v >= 0.0 else 0.0) / m)  # np.maximum(v, 0.0)
        out[r] = ed if md[r] <= threshold and ed <= threshold else np.inf


@numba.njit(cache=True, error_model="numpy")
def sax_profiles(
    p: NDArray[np.float64],
    qflat: NDArray[np.float64],
    group_m: NDArray[np.int64],
    group_size: NDArray[np.int64],
    w: int,
    bp: NDArray[np.float64],
    sq_table: NDArray[np.float64],
    flat: float,
    threshold: float,
    dense: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(queries x starts) exact distances and MINDISTs, both per sample, padded past each last start.

    ``qflat`` holds the query rows one after the other: first ``group_size[0]`` rows of
    length ``group_m[0]``, then ``group_size[1]`` of ``group_m[1]``, ... (``2 <= m <
    p.size``, ``m <= PAIRWISE_MAX``).  ``sq_table`` is the SAX table squared, ``flat`` the deviation below
    which a curve is not normalised, ``dense`` :data:`stylize.matchers.sax.DENSE`: as in
    ``sax.profiles_numpy``, a length whose share of (query, window) pairs within
    ``threshold`` by MINDIST is at least ``dense`` takes the matrix-product form of the
    exact distance, else the direct one.  Returns ``(dist, tiebreak)`` as
    :func:`stylize.matchers.sax.profiles` defines them; entries past a row's last start
    are left unset.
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
    nq = int(group_size.sum())
    first = np.empty(nq, dtype=np.int64)  # where each row starts in qflat
    group_start = np.zeros(group_m.size + 1, dtype=np.int64)
    f = 0
    for g in range(group_m.size):
        group_start[g + 1] = group_start[g] + group_size[g]
        for i in range(group_start[g], group_start[g + 1]):
            first[i] = f
            f += group_m[g]
    dist = np.empty((nq, n))
    tie = np.empty((nq, n))
    zq = np.empty(qflat.size)
    qwords = np.empty((nq, w), dtype=np.int64)
    words = np.empty((w, n), dtype=np.int64)
    cum = np.empty((w + 1, n))
    mean = np.empty(n)
    sd = np.empty(n)
    acc = np.empty(n)
    cells = np.empty(max(w, n))
    for g in range(group_m.size):
        m = group_m[g]
        lo, hi = group_start[g], group_start[g + 1]
        nwin = n - m + 1
        _window_words(p, c, c2, m, w, bp, flat, words, mean, sd, cum, acc)
        n_pass = 0
        for i in range(lo, hi):
            f = first[i]
            _query_word(qflat[f : f + m], m, w, bp, flat, zq[f : f + m], qwords[i])
            n_pass += _mindists(qwords[i], words, nwin, m, sq_table, threshold, acc, cells, tie[i])
        for i in range(lo, hi):
            z, md, out = zq[first[i] : first[i] + m], tie[i, :nwin], dist[i, :nwin]
            if n_pass == 0:
                out[:] = np.inf
            elif n_pass < dense * ((hi - lo) * nwin):
                _exact_few(z, p, mean, sd, flat, threshold, md, cells, out)
            else:
                _exact_most(z, p, sd, flat, threshold, md, acc, cells, out)
    return dist, tie
