"""SAX matcher against the textbook one-window-at-a-time SAX (tests/naive/sax.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.errors import ToonfaceError
from stylize.matchers import sax
from tests.naive import sax as naive
from tests.test_matchers_distance import _motion, _query


@pytest.mark.parametrize("a", range(3, 11))
def test_breakpoints_and_table_match_the_textbook(a):
    np.testing.assert_allclose(sax.breakpoints(a), naive.breakpoints(a), atol=1e-12)
    ref = np.array([[naive.cell(r, c, a) for c in range(a)] for r in range(a)])
    np.testing.assert_allclose(sax.sax_table(a), ref, atol=1e-12)


def test_alphabet_out_of_range_is_a_project_error():
    for a in (2, 11):
        with pytest.raises(ToonfaceError, match=r"3\.\.10"):
            sax.breakpoints(a)


def test_window_words_equal_textbook_words():
    rng = np.random.default_rng(3)
    for _ in range(4):
        p = np.cumsum(rng.normal(size=120))
        m, w, a = int(rng.integers(8, 40)), int(rng.integers(2, 8)), int(rng.integers(3, 11))
        fast = sax.window_words(p, m, w, a, 0.01)
        for r in range(0, p.size - m + 1, 7):
            assert list(fast[r]) == naive.word(p[r : r + m], w, a, 0.01)
            assert list(sax.sax_word(p[r : r + m], w, a, 0.01)) == naive.word(p[r : r + m], w, a, 0.01)


@pytest.mark.parametrize("dense", [0.0, 1.1])  # exact distances by matrix product / by gathering
def test_profiles_equal_the_textbook_profile(dense, monkeypatch):
    monkeypatch.setattr(sax, "DENSE", dense)
    rng = np.random.default_rng(8)
    for _ in range(4):
        p = np.cumsum(rng.normal(size=int(rng.integers(60, 150))))
        motion = _motion(p)
        qs = [np.cumsum(rng.normal(size=int(rng.integers(10, 40)))) for _ in range(3)]
        w, a, thr = int(rng.integers(2, 9)), int(rng.integers(3, 11)), float(rng.uniform(0.4, 1.0))
        profs = sax.profiles(motion, [_query(q) for q in qs], alphabet=a, paa=w, threshold=thr)
        for q, pr in zip(qs, profs, strict=True):
            dist, tie = naive.profile(p, q, w, a, sax.FLAT * motion.range, thr)
            np.testing.assert_allclose(pr.dist, dist, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(pr.tiebreak, tie, rtol=1e-9, atol=1e-12)
            if np.isfinite(dist).any():
                assert int(np.argmin(pr.dist)) == int(np.argmin(dist))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(6, 60), st.integers(1, 8), st.integers(3, 10))
def test_mindist_lower_bounds_the_znormalized_distance(seed, n, w, a):
    w = min(w, n)
    rng = np.random.default_rng(seed)
    x, y = rng.normal(size=n).cumsum(), rng.normal(size=n).cumsum()
    md = naive.mindist(naive.word(x, w, a, 1e-9), naive.word(y, w, a, 1e-9), n, a)
    zx, zy = naive.znorm(list(x), 1e-9), naive.znorm(list(y), 1e-9)
    ed = math.sqrt(sum((u - v) ** 2 for u, v in zip(zx, zy, strict=True)))
    assert md <= ed + 1e-9


def test_window_words_of_many_lengths_equal_one_length_at_a_time():
    rng = np.random.default_rng(31)
    p = np.cumsum(rng.normal(size=90))
    p[40:50] = p[40]  # a hold: flat windows
    ms = [4, 7, 12, 30, 90]
    for m, (words, mean, sd) in zip(ms, sax.window_words_many(p, ms, 4, 6, 0.05), strict=True):
        ref_words, ref_mean, ref_sd = sax.window_words(p, m, 4, 6, 0.05, stats=True)
        np.testing.assert_array_equal(words, ref_words)
        np.testing.assert_array_equal(mean, ref_mean)
        np.testing.assert_array_equal(sd, ref_sd)


def test_row_mean_and_std_are_numpys_to_the_bit():
    rng = np.random.default_rng(5)
    for _ in range(50):
        x = rng.normal(size=(int(rng.integers(1, 9)), int(rng.integers(3, 300)))) * rng.uniform(1e-3, 1e3)
        mean, sd = sax._mean_std_rows(x)
        np.testing.assert_array_equal(mean, x.mean(axis=1, keepdims=True))
        np.testing.assert_array_equal(sd, x.std(axis=1, keepdims=True))


def test_mindists_of_all_lengths_in_one_pass_equal_one_length_at_a_time():
    rng = np.random.default_rng(41)
    for w, a in ((4, 5), (6, 10), (9, 3)):
        table = sax.sax_table(a)
        groups = {
            m: (rng.integers(0, a, (int(rng.integers(1, 5)), w)), rng.integers(0, a, (200 - m, w)))
            for m in (12, 30, 31, 77)
        }
        got = sax._mindists(table, groups, w)
        for m, (qw, ww) in groups.items():
            want = np.sqrt(m / w) * np.sqrt(sax._sum_sq_cells(table, qw, ww)) / np.sqrt(m)
            assert np.array_equal(got[m], want)
            ref = np.array([[sax.mindist(q, ww[j : j + 1], m, a)[0] for j in range(len(ww))] for q in qw])
            np.testing.assert_allclose(got[m], ref / np.sqrt(m), rtol=1e-12)


def _curve_with_holds(rng, n):
    p = np.cumsum(rng.normal(size=n)) * 10.0 ** rng.uniform(-3, 2)
    for _ in range(int(rng.integers(0, 3))):  # holds: flat windows (some only nearly flat)
        a = int(rng.integers(0, n - 2))
        b = min(n, a + int(rng.integers(3, 60)))
        p[a:b] = p[a] + rng.normal(0, 1e-7, b - a) * rng.integers(0, 2)
    return p


def _queries_for(rng, p, count):
    qs = []
    for _ in range(count):
        kind = int(rng.integers(0, 5))
        m = int(rng.integers(2, min(300, p.size) + 1))
        if kind == 0:  # a flat query
            q = np.full(m, rng.normal())
        elif kind == 1:  # a copy of a window: distance 0 there, and MINDIST ties
            r = int(rng.integers(0, p.size - m + 1))
            q = p[r : r + m] * rng.choice([1.0, 2.0]) + rng.normal()
        elif kind == 2 and qs:  # the same samples again: tied profiles
            q = qs[int(rng.integers(0, len(qs)))].copy()
        else:
            q = np.cumsum(rng.normal(size=m))
        qs.append(q)
    qs.append(p.copy())  # as long as the motion curve: a single window (numpy's BLAS product)
    return qs


@pytest.mark.parametrize("dense", [0.0, 0.25, 1.1])
def test_compiled_profiles_equal_the_numpy_form_to_the_bit(dense, monkeypatch):
    monkeypatch.setattr(sax, "DENSE", dense)
    rng = np.random.default_rng(23 + int(10 * dense))
    for trial in range(30):
        p = _curve_with_holds(rng, int(rng.integers(20, 400)))
        motion = _motion(p)
        queries = [_query(q) for q in _queries_for(rng, p, int(rng.integers(1, 12)))]
        a = int(rng.integers(3, 11))
        w = int(rng.integers(1, 11))
        queries = [qq for qq in queries if qq.m >= w]
        thr = [0.05, 0.3, 0.45, 1.0, math.inf][trial % 5]
        got = sax.profiles(motion, queries, alphabet=a, paa=w, threshold=thr)
        want = sax.profiles_numpy(motion, queries, alphabet=a, paa=w, threshold=thr)
        assert len(got) == len(want) == len(queries)
        for g, r, qq in zip(got, want, queries, strict=True):
            assert g.query is qq and r.query is qq
            np.testing.assert_array_equal(g.starts, r.starts)
            np.testing.assert_array_equal(g.ends, r.ends)
            np.testing.assert_array_equal(g.dist, r.dist)
            np.testing.assert_array_equal(g.tiebreak, r.tiebreak)


def test_compiled_profiles_equal_the_numpy_form_on_a_strided_motion_curve():
    rng = np.random.default_rng(29)
    p = _curve_with_holds(rng, 500)[::2]  # not contiguous
    motion = _motion(p)
    assert not motion.p.flags.c_contiguous
    queries = [_query(q) for q in _queries_for(rng, p, 6)]
    got = sax.profiles(motion, queries, alphabet=6, paa=5, threshold=0.6)
    want = sax.profiles_numpy(motion, queries, alphabet=6, paa=5, threshold=0.6)
    for g, r in zip(got, want, strict=True):
        np.testing.assert_array_equal(g.dist, r.dist)
        np.testing.assert_array_equal(g.tiebreak, r.tiebreak)


def test_more_paa_segments_than_samples_or_none_are_project_errors():
    motion = _motion(np.cumsum(np.random.default_rng(2).normal(size=50)))
    queries = [_query(np.arange(12.0)), _query(np.arange(4.0))]
    for fn in (sax.profiles, sax.profiles_numpy):
        with pytest.raises(ToonfaceError, match="w=5 PAA segments is more than the 4 samples"):
            fn(motion, queries, paa=5)
    with pytest.raises(ToonfaceError, match="w must be at least 1"):
        sax.profiles(motion, queries, paa=0)
