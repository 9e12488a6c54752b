"""The paper's forms of the HMM (hmm_form="paper") and of SAX's ranking (sax_rank="mindist"),
against tests/naive/viterbi.py and against today's forms."""

from __future__ import annotations

import numpy as np
import pytest

from common.errors import ToonfaceError
from stylize.coverage import cover
from stylize.matchers import hmm, sax
from stylize.matchers.hmm_chains import back_dtype
from stylize.queries import make_queries
from tests.naive import viterbi as naive
from tests.test_matchers_distance import _motion, _query
from tests.test_matchers_keogh import _segment


def _hmm_problem(rng, m=44, n_queries=3):
    p = np.cumsum(rng.normal(0, 0.05, m))
    motion = _motion(p)
    segs = [_segment(rng, n_keys=int(rng.integers(4, 7)), fps=60.0, gaps=(2, 6)) for _ in range(n_queries)]
    queries = [q for sg in segs for q in make_queries([sg], 60.0, m, (1.0,), {})]
    return motion, queries


def _sampled_parent(sg, motion_fps=60.0):
    c = sg.parent
    n = max(2, round((c.end - c.start) / sg.fps * motion_fps) + 1)
    return c.evaluate(np.linspace(c.start, c.end, n))


def test_paper_lambda_is_the_ratio_of_sums():
    rng = np.random.default_rng(7)
    for _ in range(5):
        motion, queries = _hmm_problem(rng)
        assert queries
        prep = hmm._prepare(motion, queries, hmm_form="paper")
        free = hmm._prepare(motion, queries)
        for qq, lam, lam_free in zip(queries, prep.lams, free.lams, strict=True):
            q = _sampled_parent(qq.segment)
            want = naive.paper_lambda(list(motion.smooth), list(q))
            assert lam == pytest.approx(want, rel=1e-12)
            assert hmm.paper_lambda(motion.smooth, qq.segment) == lam
            # today's lambda is the ratio of RMS increments: the sums' ratio times sqrt(N_q / M)
            rms = np.sqrt(np.mean(np.diff(motion.smooth) ** 2)) / np.sqrt(np.mean(np.diff(q) ** 2))
            assert lam_free == pytest.approx(rms, rel=1e-12)
            assert lam == pytest.approx(lam_free * np.sqrt((motion.n - 1) / (q.size - 1)), rel=1e-12)


def test_paper_form_with_a_full_band_is_the_exact_viterbi():
    rng = np.random.default_rng(13)
    checked = 0
    for _ in range(3):
        motion, queries = _hmm_problem(rng, m=int(rng.integers(20, 40)))
        M = motion.n
        prep = hmm._prepare(motion, queries, band=M - 1, hmm_step=2, feature_frames=4.0, hmm_form="paper")
        phi_p, p, phi_q, qv, lams = prep.viterbi_args()
        cost, start, back = hmm.viterbi_batch(phi_p, p, phi_q, qv, lams, band=M - 1)
        profs = hmm.profiles(motion, queries, band=M - 1, hmm_step=2, feature_frames=4.0, hmm_form="paper")
        for s, qq in enumerate(queries):
            lam = naive.paper_lambda(list(motion.smooth), list(_sampled_parent(qq.segment)))
            ref_cost, ref_paths = naive.viterbi(phi_p, p, phi_q[s], qv[s], lam)
            np.testing.assert_allclose(cost[s], ref_cost, rtol=1e-12, atol=1e-12)
            for end in range(M):
                if ref_paths[end] is None:
                    assert not np.isfinite(cost[s][end])
                    continue
                assert list(back(s, end)) == ref_paths[end]
                assert start[s][end] == ref_paths[end][0]
                checked += 1
            # the matcher's float32 profile: cost per node / range, the same best path
            nn = len(phi_q[s])
            want = np.array(ref_cost) / nn / motion.range
            ok = np.isfinite(want)
            np.testing.assert_allclose(profs[s].dist[ok], want[ok], rtol=1e-5)
            best = int(np.argmin(want))
            assert int(np.argmin(profs[s].dist)) == best
            assert profs[s].starts[best] == ref_paths[best][0]
            assert list(profs[s].time_map(best)[1]) == ref_paths[best]
    assert checked > 50


def test_a_narrow_band_costs_no_less_in_the_paper_form():
    rng = np.random.default_rng(19)
    motion, queries = _hmm_problem(rng, m=60)
    full = hmm.profiles(motion, queries, band=59, hmm_form="paper")
    narrow = hmm.profiles(motion, queries, band=3, hmm_form="paper")
    for f, n in zip(full, narrow, strict=True):
        assert np.all(n.dist >= f.dist * (1 - 1e-6))
        assert np.any(n.dist > f.dist * (1 + 1e-6))  # some path needed a longer jump


def test_the_forms_differ_only_in_lambda_at_one_band():
    rng = np.random.default_rng(29)
    motion, queries = _hmm_problem(rng, m=80)
    kw = {"band": 4, "hmm_step": 2, "feature_frames": 4.0, "threshold": 0.5}
    for lam in (0.7, None):
        for qq in queries:
            lam_paper = hmm.paper_lambda(motion.smooth, qq.segment) if lam is None else lam
            (paper,) = hmm.profiles(motion, [qq], lam=lam, hmm_form="paper", **kw)
            (free,) = hmm.profiles(motion, [qq], lam=lam_paper, hmm_form="free", **kw)
            np.testing.assert_array_equal(paper.dist, free.dist)
            np.testing.assert_array_equal(paper.starts, free.starts)
            for e in np.flatnonzero(np.isfinite(paper.dist))[:20]:
                np.testing.assert_array_equal(paper.time_map(int(e))[1], free.time_map(int(e))[1])
    # without lam the forms' lambdas differ (the sums' ratio against the RMS ratio)
    assert not np.allclose(
        hmm._prepare(motion, queries, hmm_form="paper").lams, hmm._prepare(motion, queries).lams
    )


def test_the_paper_form_passes_through_the_lock_step():
    rng = np.random.default_rng(31)
    requests = []
    for m in (50, 70):
        motion, queries = _hmm_problem(rng, m=m)
        requests.append((motion, queries, {"band": 6, "hmm_step": 2, "hmm_form": "paper", "threshold": 0.5}))
    many = hmm.profiles_many(requests)
    for (motion, queries, kw), got in zip(requests, many, strict=True):
        alone = hmm.profiles(motion, queries, **kw)
        for a, b in zip(alone, got, strict=True):
            ok = a.dist <= kw["threshold"]
            np.testing.assert_array_equal(a.dist[ok], b.dist[ok])


def test_unknown_forms_are_one_line_project_errors():
    rng = np.random.default_rng(1)
    motion, queries = _hmm_problem(rng)
    for call, word in (
        (lambda: hmm.profiles(motion, queries, hmm_form="viterbi"), "hmm_form 'viterbi'"),
        (lambda: sax.profiles(motion, queries, sax_rank="words"), "sax_rank 'words'"),
    ):
        with pytest.raises(ToonfaceError, match=word) as e:
            call()
        assert "\n" not in str(e.value)


def test_back_pointers_widen_past_int16():
    assert back_dtype(4) is np.int16 and back_dtype(32767) is np.int16
    assert back_dtype(32768) is np.int32


def _sax_problem(rng, n=160):
    p = np.cumsum(rng.normal(0, 0.05, n))
    qs = []
    for _ in range(6):
        m = int(rng.integers(12, 50))
        a = int(rng.integers(0, n - m))
        qs.append(_query(p[a : a + m] * rng.uniform(0.5, 2) + rng.normal(0, 0.004, m)))
    return _motion(p), qs


def test_mindist_rank_swaps_dist_and_tiebreak():
    rng = np.random.default_rng(37)
    for _ in range(5):
        motion, qs = _sax_problem(rng)
        exact = sax.profiles(motion, qs, threshold=0.5)
        md = sax.profiles(motion, qs, threshold=0.5, sax_rank="mindist")
        for e, m in zip(exact, md, strict=True):
            ok = np.isfinite(e.dist)
            assert ok.any()
            np.testing.assert_array_equal(np.isfinite(m.dist), ok)
            np.testing.assert_array_equal(m.dist[ok], e.tiebreak[ok])
            np.testing.assert_array_equal(m.tiebreak[ok], e.dist[ok])
            assert np.all(m.dist[ok] <= m.tiebreak[ok] + 1e-12)  # MINDIST lower-bounds the distance


def test_mindist_rank_accepts_the_smallest_mindist():
    rng = np.random.default_rng(41)
    differ = 0
    for _ in range(12):
        motion, _ = _sax_problem(rng)
        q = _query(np.cumsum(rng.normal(0, 0.05, int(rng.integers(12, 50)))))  # no copy: a loose match
        exact = sax.profiles(motion, [q], threshold=1.2)
        md = sax.profiles(motion, [q], threshold=1.2, sax_rank="mindist")
        got_e, got_m = cover(motion.n, exact, threshold=1.2), cover(motion.n, md, threshold=1.2)
        e = exact[0]
        ok = np.flatnonzero(np.isfinite(e.dist))
        assert bool(ok.size) == bool(got_e) == bool(got_m)
        if not ok.size:
            continue
        # by MINDIST, then the exact distance, then the earliest start
        want = ok[np.lexsort((e.starts[ok], e.dist[ok], e.tiebreak[ok]))[0]]
        assert (got_m[0].start, got_m[0].distance) == (int(e.starts[want]), float(e.tiebreak[want]))
        assert got_e[0].start == int(e.starts[ok[np.argmin(e.dist[ok])]])
        differ += got_m[0].start != got_e[0].start
    assert differ > 0  # SAX's own approximation shows: another window wins
