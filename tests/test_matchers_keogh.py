"""Keogh's scaling as the paper states it (scaling="keogh"): queries, the distance and SAX
matchers against the loops of tests/naive/keogh.py, and a planted copy with a stretched middle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.errors import ToonfaceError
from curves.model import Curve, Key
from stylize.coverage import cover
from stylize.matchers import distance, sax
from stylize.queries import TABLE_STEP, KeoghQuery, Query, make_keogh_queries, make_queries
from stylize.segmentation import ExampleSegment, curve_table
from tests.naive import keogh as naive
from tests.test_matchers_distance import _motion


def _segment(rng, n_keys=12, fps=30.0, gaps=(2, 9)):
    """An example segment of most of ``n_keys`` (>= 4) Bezier keys at irregular whole frames."""
    t = np.cumsum(rng.integers(gaps[0], gaps[1], n_keys)).astype(float)
    v = np.cumsum(rng.normal(0, 0.3, n_keys))
    s = rng.normal(0, 0.05, n_keys)
    parent = Curve(
        "x", [Key(float(a), float(b), "bezier", float(c), float(c)) for a, b, c in zip(t, v, s, strict=True)]
    )
    first, last = int(rng.integers(0, 2)), n_keys - 1 - int(rng.integers(0, 2))
    return ExampleSegment("x", "rand", first, last, fps, parent, 60.0)


def _keogh(rng, n_frames=10_000, scales=(0.8, 1.0, 1.25)):
    qs = make_keogh_queries([_segment(rng)], 60.0, n_frames, scales, {})
    assert len(qs) == 1 and isinstance(qs[0], KeoghQuery)
    return qs[0]


def test_keogh_queries_are_the_segment_with_its_middle_stretched():
    rng = np.random.default_rng(3)
    for trial in range(8):
        segs = [_segment(rng) for _ in range(3)]
        scales = ((0.8, 1.0, 1.25), (1.0,), (0.5, 2.0))[trial % 3]
        tables: dict = {}
        got = make_keogh_queries(segs, 60.0, 10_000, scales, tables)
        assert len(got) == len(segs)
        for sg, kq in zip(segs, got, strict=True):
            S = sg.span_frames(60.0)
            assert (kq.segment, kq.span, kq.scale) == (sg, S, 1.0)
            assert kq.left == kq.right == S // 3 and kq.middle == S - 2 * (S // 3)
            lo = max(1, round(min(scales) * kq.middle))
            assert list(kq.mids) == list(range(lo, max(lo, round(max(scales) * kq.middle)) + 1))
            # q is the uniform query at scale 1, to the bit
            (uni,) = make_queries([sg], 60.0, 10_000, (1.0,), {})
            np.testing.assert_array_equal(kq.q, uni.q)
            # each variant: the parent's table read at the piecewise times of tests/naive/keogh.py
            x, y = curve_table(sg.parent, 60.0 / sg.fps / TABLE_STEP)
            for v, k in enumerate(kq.mids):
                want = np.interp(naive.variant_times(kq, int(k)) + sg.origin, x, y)
                np.testing.assert_allclose(kq.variant(v), want, rtol=0, atol=1e-12)
                assert kq.variant(v).size == 2 * kq.left + k + 1
            tau, at = kq.time_map(5, int(kq.mids[0]))
            assert np.all(np.diff(tau) > 0) and np.all(np.diff(at) > 0) and tau[-1] == sg.duration
    # variants longer than n_frames are left out; a segment none of whose variants fits, too
    kq = _keogh(np.random.default_rng(8))
    short = make_keogh_queries([kq.segment], 60.0, 2 * kq.left + int(kq.mids[1]) + 1, (0.8, 1.25), {})
    assert list(short[0].mids) == list(kq.mids[:2])
    assert make_keogh_queries([kq.segment], 60.0, 2 * kq.left + int(kq.mids[0]), (0.8, 1.25), {}) == []
    # a segment under 3 frames cannot be split: queried whole at scale 1
    tiny = ExampleSegment("x", "t", 0, 1, 60.0, Curve("x", [Key(0.0, 0.0), Key(2.0, 1.0)]), 60.0)
    (q,) = make_keogh_queries([tiny], 60.0, 100, (0.8, 1.25), {})
    assert type(q) is Query and q.span == 2
    with pytest.raises(ToonfaceError, match="unknown scaling 'stretch'"):
        make_queries([tiny], 60.0, 100, (1.0,), {}, scaling="stretch")


def _compare(pr, want, kq, with_tie=False):
    assert pr.query is kq
    np.testing.assert_array_equal(pr.starts, [w[0] for w in want])
    np.testing.assert_array_equal(pr.ends, [w[1] for w in want])
    np.testing.assert_allclose(pr.dist, [w[2] for w in want], rtol=1e-9, atol=1e-12)
    if with_tie:
        np.testing.assert_allclose(pr.tiebreak, [w[3] for w in want], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(pr.scales, [w[-2] for w in want])
    for i, w in enumerate(want):
        tau, at = pr.time_map(i)
        t2, a2 = kq.time_map(w[0], int(kq.mids[w[-1]]))
        np.testing.assert_array_equal(tau, t2)
        np.testing.assert_array_equal(at, a2)
        assert at[0] == w[0] and at[-1] == w[1]


@pytest.mark.parametrize("offset", ["mean", "start", "none"])
def test_distance_keogh_profiles_equal_the_naive_loops(offset):
    rng = np.random.default_rng(17)
    for trial in range(6):
        kqs = [_keogh(rng) for _ in range(2)]
        n = int(max(2 * kq.left + kq.mids[-1] for kq in kqs)) + int(rng.integers(5, 60))
        p = np.cumsum(rng.normal(size=n))
        free = None if trial % 2 == 0 else rng.random(n - 1) < 0.97
        plain = Query(kqs[0].segment, kqs[0].span, kqs[0].q)
        got = distance.profiles(_motion(p), [kqs[0], plain, kqs[1]], offset=offset, free=free)
        # a plain query among Keogh ones gets the profile it gets alone
        (alone,) = distance.profiles(_motion(p), [plain], offset=offset, free=free)
        np.testing.assert_array_equal(got[1].dist, alone.dist)
        for kq, pr in zip(kqs, (got[0], got[2]), strict=True):
            want = naive.distance_candidates(p, kq, offset, free)
            assert want or trial % 2  # without free every start pairs
            _compare(pr, want, kq)


@pytest.mark.parametrize("rank", ["exact", "mindist"])
def test_sax_keogh_profiles_equal_the_naive_loops(rank):
    rng = np.random.default_rng(23)
    seen = 0
    for _ in range(5):
        kq = _keogh(rng)
        n = 2 * kq.left + int(kq.mids[-1]) + int(rng.integers(5, 60))
        p = np.cumsum(rng.normal(0, 0.05, n))
        # plant the query so that some windows pass the threshold
        a = int(rng.integers(0, n - kq.span))
        p[a : a + kq.span + 1] = kq.q * 3 + p[a] + rng.normal(0, 0.01, kq.span + 1)
        (pr,) = sax.profiles(_motion(p), [kq], alphabet=5, paa=4, threshold=0.6, sax_rank=rank)
        want = naive.sax_candidates(p, kq, 4, 5, 0.6, rank)
        assert want
        _compare(pr, want, kq, with_tie=True)
        seen += int(np.isfinite(pr.dist).sum())
        assert a in pr.starts and np.isfinite(pr.dist[pr.starts == a]).all()  # the planted copy passes
    assert seen > 5


def test_keogh_finds_a_planted_copy_with_a_stretched_middle():
    rng = np.random.default_rng(5)
    kq = _keogh(rng)
    v = len(kq.mids) - 2  # a middle stretched by about 1.2
    planted = kq.variant(v)
    p = np.cumsum(rng.normal(0, 0.002, 100 + planted.size + 80))
    p[100 : 100 + planted.size] += planted - planted[0]
    p[100 + planted.size :] += planted[-1] - planted[0]
    profs = distance.profiles(_motion(p), [kq])
    (m,) = cover(p.size, profs, threshold=0.05)
    k = int(kq.mids[v])
    assert (m.start, m.end) == (100, 100 + planted.size - 1)
    assert m.scale == (kq.left + k) / kq.span  # (q_r(x1) - q_l(x1)) / q_length
    np.testing.assert_array_equal(m.motion_samples, [100, 100 + kq.left, 100 + kq.left + k, m.end])
    # the uniform form at its three factors does not find this span
    uni = make_queries([kq.segment], 60.0, p.size, (0.8, 1.0, 1.25), {})
    um = cover(p.size, distance.profiles(_motion(p), uni), threshold=0.05)
    assert all(u.distance > m.distance for u in um)


def test_sax_keogh_needs_paa_cells_within_the_shortest_candidate():
    kq = _keogh(np.random.default_rng(2))
    p = np.cumsum(np.random.default_rng(1).normal(size=400))
    too_many = 2 * kq.left + int(kq.mids[0]) + 2
    with pytest.raises(ToonfaceError, match=f"w={too_many} PAA segments"):
        sax.profiles(_motion(p), [kq], paa=too_many)


def test_naive_pairing_rule_prefers_the_unstretched_middle_on_ties():
    """The reference's tie rule itself: equal right distances go to the middle nearest its length."""
    kq = _keogh(np.random.default_rng(9))
    got = naive._pair(400, kq, lambda a: 0.0 if a == 0 else math.inf, lambda b: 1.0, None)
    (a, v, b) = got[0]
    assert a == 0 and int(kq.mids[v]) == kq.middle and b == kq.left + kq.middle


@pytest.mark.parametrize("method", ["distance", "sax"])
def test_keogh_runs_through_the_pipeline(method, monkeypatch):
    """stylize(..., scaling="keogh"): matches carry the paper's ScalingFactor and a three-part time map."""
    from curves.model import Database, Take
    from stylize.coverage import Coverage
    from stylize.pipeline import stylize

    rng = np.random.default_rng(12)
    sg = _segment(rng, n_keys=14, fps=60.0)
    example = Take({"jawOpen": Curve("jawOpen", sg.parent.keys)}, 60.0, meta={"name": "ex"})
    (kq,) = make_keogh_queries([sg], 60.0, 10_000, (0.8, 1.25), {})
    motion = np.concatenate([kq.variant(len(kq.mids) - 2), kq.variant(1)[1:]])
    take = Take({"jawOpen": Curve("jawOpen", [Key(float(i), float(v)) for i, v in enumerate(motion)])}, 60.0)
    seen = []
    result = Coverage.result

    def record(self):
        out = result(self)
        seen.extend(out)
        return out

    monkeypatch.setattr(Coverage, "result", record)
    out, rep = stylize(take, Database([example]), method, scaling="keogh", mirror=None)
    assert rep.total.matches >= 1 and np.all(np.isfinite(out["jawOpen"].values))
    assert np.all(np.diff(out["jawOpen"].times) > 0)
    assert seen
    for m in seen:
        assert m.example_times.size == m.motion_samples.size == 4
        assert (m.motion_samples[0], m.motion_samples[-1]) == (m.start, m.end)
        span = m.segment.span_frames(60.0)
        assert m.scale == (m.motion_samples[2] - m.motion_samples[0]) / span  # (q_r(x1) - q_l(x1)) / q_length
