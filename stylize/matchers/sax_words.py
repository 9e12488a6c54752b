"""SAX words and MINDIST: the symbolic primitives of the SAX matcher (Lin et al. 2003).

A series is z-normalised (:func:`znorm`; a series whose standard deviation
is below ``flat`` becomes all zeros), reduced by PAA to ``w`` means of
equal, fractional length (:func:`paa_of`, :func:`paa_rows`) and each mean
mapped to one of ``a`` symbols by the breakpoints that cut N(0, 1) into
``a`` equiprobable areas (:func:`breakpoints`, :func:`sax_word`).
:func:`window_words` and :func:`window_words_many` give the words of every
window of a motion curve at once.  Words are compared by the lookup table
(:func:`sax_table`) and

    MINDIST(Q', P') = sqrt(n / w) * sqrt(sum_i dist(q'_i, p'_i)^2)      (:func:`mindist`)

:func:`_mindists` is MINDIST per sample of each query length's words
against its windows' words, as :func:`stylize.matchers.sax.profiles_numpy`
reads it.

Guarantees, each checked in tests/test_matchers_sax.py against the
textbook SAX of tests/naive/sax.py or against the one-at-a-time form:

- breakpoints and table are the textbook ones, and an alphabet outside
  3..10 is a :class:`~common.errors.ToonfaceError`
  (``test_breakpoints_and_table_match_the_textbook``,
  ``test_alphabet_out_of_range_is_a_project_error``);
- the windows' words and :func:`sax_word` are the textbook words
  (``test_window_words_equal_textbook_words``);
- :func:`window_words_many` equals :func:`window_words` length by length,
  to the bit (``test_window_words_of_many_lengths_equal_one_length_at_a_time``);
- :func:`_mean_std_rows` is numpy's ``mean`` and ``std`` over rows, to the
  bit (``test_row_mean_and_std_are_numpys_to_the_bit``);
- :func:`_mindists` of all lengths in one pass equals
  :func:`_sum_sq_cells` one length at a time to the bit, and
  :func:`mindist` to 1e-12
  (``test_mindists_of_all_lengths_in_one_pass_equal_one_length_at_a_time``);
- MINDIST lower-bounds the Euclidean distance of the z-normalised series
  (``test_mindist_lower_bounds_the_znormalized_distance``, on the textbook
  form).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.stats import norm

from common.errors import ToonfaceError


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
