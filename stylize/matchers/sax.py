"""Second approach: SAX, symbolic aggregate approximation (paper, "Second Approach"; Lin et al. 2003).

Both the query q (an example segment, stretched by each ScalingFactor) and
every window of the motion curve of the same length n (the sliding window
for unequal lengths) are z-normalised, reduced by PAA to ``w`` means and
mapped to symbols of an alphabet of ``a`` (3..10) letters through the
breakpoints that cut N(0, 1) into ``a`` equiprobable areas.  Words are
compared with the SAX lookup table ``dist(r, c) = 0 if |r - c| <= 1 else
beta_{max(r,c)-1} - beta_{min(r,c)}`` and

    MINDIST(Q', P') = sqrt(n / w) * sqrt(sum_i dist(q'_i, p'_i)^2)      (paper, eq. for min dist)

Threshold and ranking (the scale is per sample: distance / sqrt(n))
    MINDIST lower-bounds the Euclidean distance of the z-normalised curves,
    so a window whose ``MINDIST / sqrt(n)`` exceeds ``threshold`` cannot be
    within the threshold and its exact distance is never computed; that is
    where SAX saves work.  The rest get the exact z-normalised distance,
    which ranks them and must itself be within ``threshold`` (SAX words alone
    are too coarse to rank: words differing by at most one letter per cell
    all have MINDIST 0, and long segments of the wrong shape would be
    accepted first).  Equal distances go to the smaller MINDIST.

Flat curves
    A window (or query) whose standard deviation is below ``FLAT`` times the
    channel's range is not normalised (its z-normalisation is all zeros),
    so that a hold matches a hold and not amplified tracker noise.

Computation
    :func:`profiles` runs one compiled pass per call
    (:mod:`stylize.matchers._sax_kernel`) that repeats the arithmetic of the
    numpy form, :func:`profiles_numpy`, operation for operation, so both give
    the same profiles to the bit.  Per query length, the exact distances of
    the windows MINDIST lets through are summed directly when fewer than
    ``DENSE`` of the (query, window) pairs pass, else from one dot product
    per window (numpy's matrix-product form); both forms are kept because
    their last bits differ.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.stats import norm

from stylize._pairwise import PAIRWISE_MAX
from stylize.errors import ToonfaceError
from stylize.matchers import MotionCurve, Profile, Query
from stylize.matchers._sax_kernel import sax_profiles

FLAT = 0.01
DENSE = 0.25  # above this fraction of windows passing MINDIST, exact distances by one matrix product


@lru_cache(maxsize=16)
def breakpoints(alphabet: int) -> NDArray[np.float64]:
    """The ``a - 1`` Gaussian breakpoints beta_1..beta_{a-1} (normal quantiles i/a)."""
    if not 3 <= alphabet <= 10:
        raise ToonfaceError(f"SAX alphabet must have 3..10 symbols, got {alphabet}")
    return norm.ppf(np.arange(1, alphabet) / alphabet)


@lru_cache(maxsize=16)
def _sq_table(alphabet: int) -> NDArray[np.float64]:
    """The SAX table squared, cell by cell (what MINDIST sums)."""
    t = sax_table(alphabet)
    return t * t


@lru_cache(maxsize=16)
def sax_table(alphabet: int) -> NDArray[np.float64]:
    """The SAX symbol distance lookup table (a x a)."""
    b = breakpoints(alphabet)
    r, c = np.meshgrid(np.arange(alphabet), np.arange(alphabet), indexing="ij")
    hi, lo = np.maximum(r, c), np.minimum(r, c)
    return np.where(np.abs(r - c) <= 1, 0.0, b[np.clip(hi - 1, 0, None)] - b[np.clip(lo, None, alphabet - 2)])


def znorm(x: NDArray[np.float64], flat: float) -> NDArray[np.float64]:
    """Zero mean, unit (population) standard deviation; zeros if std < ``flat``."""
    sd = float(np.std(x))
    return np.zeros_like(x) if sd < flat else (x - x.mean()) / sd


def paa_of(x: NDArray[np.float64], w: int) -> NDArray[np.float64]:
    """Piecewise aggregate approximation: ``w`` means of equal (fractional) length."""
    n = x.size
    c = np.concatenate([[0.0], np.cumsum(x)])
    edges = np.arange(w + 1) * (n / w)
    return np.diff(_cum_at(c, x, edges)) * (w / n)


def _cum_at(c: NDArray[np.float64], x: NDArray[np.float64], pos: NDArray[np.float64]) -> NDArray[np.float64]:
    """Integral of the step function x over [0, pos) from its cumulative sum c."""
    j = np.minimum(np.floor(pos).astype(np.int64), x.size - 1)
    return c[j] + (pos - j) * x[j]


def sax_word(x: NDArray[np.float64], w: int, alphabet: int, flat: float) -> NDArray[np.int64]:
    """The SAX word (symbols 0..a-1) of a series: z-normalise, PAA, discretise."""
    return np.searchsorted(breakpoints(alphabet), paa_of(znorm(x, flat), w), side="right")


def paa_rows(x: NDArray[np.float64], w: int) -> NDArray[np.float64]:
    """:func:`paa_of` of every row of ``x``."""
    n = x.shape[1]
    c = np.concatenate([np.zeros((x.shape[0], 1)), np.cumsum(x, axis=1)], axis=1)
    j, frac = _paa_edges(n, w)
    cum = c[:, j] + frac * x[:, j]
    return np.diff(cum, axis=1) * (w / n)


@lru_cache(maxsize=1024)
def _paa_edges(n: int, w: int) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Where the ``w + 1`` PAA cell edges of a length-``n`` series fall: (sample, fraction past it)."""
    pos = np.arange(w + 1) * (n / w)
    j = np.minimum(np.floor(pos).astype(np.int64), n - 1)
    return j, (pos - j)[None, :]


def _mean_std_rows(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``x.mean(axis=1, keepdims=True)``, ``x.std(axis=1, keepdims=True)`` by numpy's own steps, once."""
    n = x.shape[1]
    mean = np.add.reduce(x, axis=1, keepdims=True) / n
    d = x - mean
    np.multiply(d, d, out=d)
    return mean, np.sqrt(np.add.reduce(d, axis=1, keepdims=True) / n)


def window_words(p: NDArray[np.float64], m: int, w: int, alphabet: int, flat: float, stats: bool = False):
    """SAX words of every length-``m`` window of ``p`` (shape (n - m + 1, w)), vectorised.

    With ``stats=True`` returns ``(words, window means, window standard deviations)``.
    """
    n = p.size
    nwin = n - m + 1
    c = np.concatenate([[0.0], np.cumsum(p)])
    c2 = np.concatenate([[0.0], np.cumsum(p * p)])
    r = np.arange(nwin)
    mean = (c[r + m] - c[r]) / m
    sd = np.sqrt(np.maximum((c2[r + m] - c2[r]) / m - mean * mean, 0.0))
    edges = r[:, None] + np.arange(w + 1)[None, :] * (m / w)
    cells = np.diff(_cum_at(c, p, edges), axis=1) * (w / m)
    flat_win = sd < flat
    z = (cells - mean[:, None]) / np.where(flat_win, 1.0, sd)[:, None]
    z[flat_win] = 0.0
    words = np.searchsorted(breakpoints(alphabet), z, side="right")
    return (words, mean, sd) if stats else words


def window_words_many(
    p: NDArray[np.float64], ms: Sequence[int], w: int, alphabet: int, flat: float
) -> list[tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]]:
    """:func:`window_words` ``(words, means, sds)`` for several window lengths in one pass.

    The same arithmetic on a padded (lengths x starts) array, element for
    element, so each result equals ``window_words(p, m, ..., stats=True)``.
    """
    n = p.size
    m = np.asarray(ms, dtype=np.int64)
    c = np.concatenate([[0.0], np.cumsum(p)])
    c2 = np.concatenate([[0.0], np.cumsum(p * p)])
    r = np.arange(n - int(m.min()) + 1)[None, :]
    rr = np.where(r <= (n - m)[:, None], r, 0)
    rm = rr + m[:, None]
    mean = (c[rm] - c[rr]) / m[:, None]
    sd = np.sqrt(np.maximum((c2[rm] - c2[rr]) / m[:, None] - mean * mean, 0.0))
    edges = rr[:, :, None] + np.arange(w + 1)[None, None, :] * (m / w)[:, None, None]
    cells = np.diff(_cum_at(c, p, edges), axis=2) * (w / m)[:, None, None]
    flat_win = sd < flat
    z = (cells - mean[:, :, None]) / np.where(flat_win, 1.0, sd)[:, :, None]
    z[flat_win] = 0.0
    words = np.searchsorted(breakpoints(alphabet), z, side="right")
    out = []
    for k, mk in enumerate(m):
        nwin = n - int(mk) + 1
        out.append((words[k, :nwin], mean[k, :nwin], sd[k, :nwin]))
    return out


def mindist(
    word_q: NDArray[np.int64], words: NDArray[np.int64], n: int, alphabet: int
) -> NDArray[np.float64]:
    """MINDIST of one word against many (paper, eq. for min dist)."""
    w = word_q.size
    d = sax_table(alphabet)[word_q[None, :], words]
    return np.sqrt(n / w) * np.sqrt(np.sum(d * d, axis=1))


def _sum_sq_cells(
    table: NDArray[np.float64], qwords: NDArray[np.int64], words: NDArray[np.int64]
) -> NDArray[np.float64]:
    """``sum_i dist(q_i, p_i)^2`` of every query word against every window word.

    Below 8 cells numpy's sum over the cell axis adds them in order, so the
    squared table is gathered and added one cell at a time (no (queries x
    windows x w) array, same sums); from 8 cells on the plain sum.
    """
    w = qwords.shape[1]
    if w >= 8:
        cells = table[qwords[:, None, :], words[None, :, :]]
        return np.sum(cells * cells, axis=2)
    sq = table * table
    acc = sq[qwords[:, None, 0], words[None, :, 0]]
    for k in range(1, w):
        acc += sq[qwords[:, None, k], words[None, :, k]]
    return acc


def _mindists(
    table: NDArray[np.float64], groups: dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]], w: int
) -> dict[int, NDArray[np.float64]]:
    """``MINDIST / sqrt(m)`` of each length ``m``'s query words against its window words.

    Below 8 cells all lengths go through one padded (queries x windows)
    gather, cell by cell in order as :func:`_sum_sq_cells` adds them
    (elementwise, so the same sums); from 8 cells on one length at a time.
    """
    ms = list(groups)
    if w >= 8 or len(ms) < 2:
        return {
            m: np.sqrt(m / w) * np.sqrt(_sum_sq_cells(table, qw, ww)) / np.sqrt(m)
            for m, (qw, ww) in groups.items()
        }
    nwin = max(groups[m][1].shape[0] for m in ms)
    W = np.zeros((len(ms), nwin, w), dtype=np.int64)
    for g, m in enumerate(ms):
        ww = groups[m][1]
        W[g, : ww.shape[0]] = ww
    QW = np.concatenate([groups[m][0] for m in ms])
    gq = np.repeat(np.arange(len(ms)), [groups[m][0].shape[0] for m in ms])
    Wq = W[gq]  # (queries, windows, w): each query row against its own length's windows
    sq = table * table
    acc = sq[QW[:, None, 0], Wq[:, :, 0]]
    for k in range(1, w):
        acc += sq[QW[:, None, k], Wq[:, :, k]]
    out, r = {}, 0
    for m in ms:
        nq, nw = groups[m][0].shape[0], groups[m][1].shape[0]
        out[m] = np.sqrt(m / w) * np.sqrt(acc[r : r + nq, :nw]) / np.sqrt(m)
        r += nq
    return out


def profiles_numpy(
    motion: MotionCurve,
    queries: Sequence[Query],
    *,
    alphabet: int = 5,
    paa: int = 4,
    threshold: float = 0.45,
    cache: dict | None = None,
    **_: object,
) -> list[Profile]:
    """:func:`profiles` in numpy: the form the compiled kernel reproduces to the bit.

    Queries of equal length are handled together; ``cache`` (a dict, per
    motion curve) keeps the windows' SAX words between calls.  :func:`profiles`
    hands it the lengths the kernel does not take (a single window, whose
    matrix product numpy does by BLAS).

    Returns
    -------
    list of Profile
        ``dist`` = exact z-normalised Euclidean distance / sqrt(n) where
        both it and ``MINDIST / sqrt(n)`` are within ``threshold`` (else
        inf), ``tiebreak`` = ``MINDIST / sqrt(n)``.
    """
    breakpoints(alphabet)  # validates
    table = sax_table(alphabet)
    p = motion.p
    flat = FLAT * motion.range
    cache = {} if cache is None else cache
    by_m: dict[int, list[int]] = {}
    for i, qq in enumerate(queries):
        if paa > qq.m:
            raise ToonfaceError(f"SAX: w={paa} PAA segments is more than the {qq.m} samples of a segment")
        by_m.setdefault(qq.m, []).append(i)
    out: list[Profile | None] = [None] * len(queries)
    missing = [m for m in by_m if ("sax", m, paa, alphabet, flat) not in cache]
    if missing:  # the windows' words of every new length at once
        for m, ww in zip(missing, window_words_many(p, missing, paa, alphabet, flat), strict=True):
            cache[("sax", m, paa, alphabet, flat)] = ww
    pc = np.ascontiguousarray(p)
    # the query words of every length first, then their MINDISTs of all lengths in one pass
    zq: dict[int, tuple[NDArray[np.float64], NDArray[np.int64]]] = {}
    for m, idx in by_m.items():
        Q = np.stack([queries[i].q for i in idx])
        qmu, qsd = _mean_std_rows(Q)
        qflat = qsd[:, 0] < flat
        ZQ = (Q - qmu) / np.where(qflat[:, None], 1.0, qsd)
        ZQ[qflat] = 0.0
        zq[m] = ZQ, np.searchsorted(breakpoints(alphabet), paa_rows(ZQ, paa), side="right")
    mds = _mindists(table, {m: (zq[m][1], cache[("sax", m, paa, alphabet, flat)][0]) for m in by_m}, paa)
    for m, idx in by_m.items():
        _, mu, sd = cache[("sax", m, paa, alphabet, flat)]
        # every length-m window as a row (sliding_window_view without its checks)
        win = np.ndarray((p.size - m + 1, m), dtype=pc.dtype, buffer=pc, strides=(pc.strides[0],) * 2)
        ZQ = zq[m][0]
        md = mds[m]
        dist = np.full(md.shape, np.inf)
        passed = md <= threshold
        n_pass = int(np.count_nonzero(passed))
        if n_pass and n_pass < DENSE * passed.size:
            # few windows pass the lower bound: exact distance for those only
            b, r = np.nonzero(passed)
            fl = sd[r] < flat
            zw = (win[r] - mu[r, None]) / np.where(fl, 1.0, sd[r])[:, None]
            zw[fl] = 0.0
            ed = np.sqrt(np.sum((zw - ZQ[b]) ** 2, axis=1) / m)
            dist[b, r] = np.where(ed <= threshold, ed, np.inf)
        elif n_pass:
            # most pass (a coarse word): one matrix product is cheaper than gathering windows
            wflat = sd < flat
            zq2 = np.sum(ZQ * ZQ, axis=1, keepdims=True)
            zw2 = np.where(wflat, 0.0, float(m))[None, :]
            dot = (ZQ @ win.T) / np.where(wflat, 1.0, sd)[None, :]  # sum(zq) = 0 removes the mean
            dot[:, wflat] = 0.0
            ed = np.sqrt(np.maximum(zq2 + zw2 - 2 * dot, 0.0) / m)
            dist = np.where(passed & (ed <= threshold), ed, np.inf)
        starts = np.arange(md.shape[1])
        for row, i in enumerate(idx):
            qq = queries[i]
            out[i] = Profile(qq, starts, starts + qq.span, dist[row], md[row])
    return [pr for pr in out if pr is not None]


def profiles(
    motion: MotionCurve,
    queries: Sequence[Query],
    *,
    alphabet: int = 5,
    paa: int = 4,
    threshold: float = 0.45,
    **_: object,
) -> list[Profile]:
    """SAX profiles of every query (module docstring).

    One compiled pass (:func:`stylize.matchers._sax_kernel.sax_profiles`) for
    every query shorter than the motion curve: the same arithmetic as
    :func:`profiles_numpy`, so the same profiles to the bit.  A query as long
    as the motion curve (a single window, whose product numpy does by BLAS)
    or longer than ``PAIRWISE_MAX`` samples goes to :func:`profiles_numpy`.
    The windows' words are computed afresh in each call (cheaper than a
    cache: most lengths of a call are new to the motion curve).

    Returns
    -------
    list of Profile
        ``dist`` = exact z-normalised Euclidean distance / sqrt(n) where
        both it and ``MINDIST / sqrt(n)`` are within ``threshold`` (else
        inf), ``tiebreak`` = ``MINDIST / sqrt(n)``.
    """
    bp = breakpoints(alphabet)  # validates
    if paa < 1:
        raise ToonfaceError(f"SAX: w={paa} PAA segments; w must be at least 1")
    p = np.ascontiguousarray(motion.p, dtype=np.float64)
    n = p.size
    flat = FLAT * motion.range
    by_m: dict[int, list[int]] = {}
    numpy_rows: list[int] = []
    for i, qq in enumerate(queries):
        m = qq.q.size
        if paa > m:
            raise ToonfaceError(f"SAX: w={paa} PAA segments is more than the {m} samples of a segment")
        if m < n and m <= PAIRWISE_MAX:
            by_m.setdefault(m, []).append(i)
        else:
            numpy_rows.append(i)
    out: list[Profile | None] = [None] * len(queries)
    if numpy_rows:
        done = profiles_numpy(
            motion, [queries[i] for i in numpy_rows], alphabet=alphabet, paa=paa, threshold=threshold
        )
        for i, pr in zip(numpy_rows, done, strict=True):
            out[i] = pr
    if by_m:
        order = [i for idx in by_m.values() for i in idx]
        qflat = np.concatenate([queries[i].q for i in order]).astype(np.float64, copy=False)
        ms = np.fromiter(by_m, dtype=np.int64, count=len(by_m))
        counts = np.fromiter(map(len, by_m.values()), dtype=np.int64, count=len(by_m))
        dist, tie = sax_profiles(
            p, qflat, ms, counts, paa, bp, _sq_table(alphabet), flat, float(threshold), float(DENSE)
        )
        # starts, and starts + span, as views of one range (the values of np.arange(nwin) + span)
        ranges = np.arange(2 * n + 1)
        lo = 0
        for m, idx in by_m.items():
            nwin, hi = n - m + 1, lo + len(idx)
            s = ranges[:nwin]
            for i, d, t in zip(idx, dist[lo:hi, :nwin], tie[lo:hi, :nwin], strict=True):
                qq = queries[i]
                e = ranges[qq.span : qq.span + nwin] if 0 <= qq.span <= n else s + qq.span
                out[i] = Profile(qq, s, e, d, t)
            lo = hi
    return [pr for pr in out if pr is not None]
