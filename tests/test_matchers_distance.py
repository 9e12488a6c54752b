"""Distance matcher: the FFT SSE profile against the brute-force scan (tests/naive/sse.py)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from curves.model import Curve, Key
from stylize.coverage import cover
from stylize.matchers import distance
from stylize.motion import MotionCurve
from stylize.queries import Query
from stylize.segmentation import ExampleSegment
from tests.naive import sse as naive


def _motion(p):
    p = np.asarray(p, float)
    return MotionCurve("x", p, 60.0, 0.0, p, np.gradient(p), np.gradient(np.gradient(p)))


def _query(q, span=None):
    q = np.asarray(q, float)
    parent = Curve("x", [Key(float(i), float(v)) for i, v in enumerate(q)])
    seg = ExampleSegment("x", "rand", 0, q.size - 1, 60.0, parent)
    return Query(seg, q.size - 1, q)


@pytest.mark.parametrize("offset", ["mean", "start", "none"])
def test_fft_profile_equals_brute_force(offset):
    rng = np.random.default_rng(11)
    for trial in range(6):
        p = np.cumsum(rng.normal(size=int(rng.integers(40, 200)))) + rng.normal(0, 5)
        qs = [np.cumsum(rng.normal(size=int(rng.integers(3, 40)))) for _ in range(5)]
        motion = _motion(p)
        profs = distance.profiles(motion, [_query(q) for q in qs], offset=offset)
        for q, pr in zip(qs, profs, strict=True):
            ref = naive.sse_scan(p, q, offset)
            got = (pr.dist * motion.range) ** 2 * q.size
            np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-8 * (1 + ref.max()))
            assert int(np.argmin(got)) == int(np.argmin(ref))
        # the accepted match (best over all queries, one segment each) is the brute-force argmin
        best = naive.best_match(p, qs, offset)
        lone = [[pr] for pr in profs]
        picks = [cover(p.size, g, threshold=np.inf)[0] for g in lone]
        d = [m.distance for m in picks]
        i = int(np.argmin(d))
        assert (i, picks[i].start) == best[:2], trial


def test_cover_is_longest_first_and_never_overlaps():
    rng = np.random.default_rng(5)
    p = np.cumsum(rng.normal(size=300))
    qs = [p[40:140] + rng.normal(0, 0.01, 100), p[150:190].copy(), p[10:40].copy(), p[100:130].copy()]
    profs = distance.profiles(_motion(p), [_query(q) for q in qs])
    ms = cover(p.size, profs, threshold=0.05)
    assert ms[0].start in (39, 40, 41) or any(m.start in (39, 40, 41) for m in ms)
    spans = sorted((m.start, m.end) for m in ms)
    for (_a0, a1), (b0, _) in itertools.pairwise(spans):
        assert b0 >= a1
    # the two later queries overlap the first match's span: they cannot land inside it
    assert all(not (40 < m.start < 139) for m in ms if m.end - m.start < 99)


def test_motion_curve_without_curvature_keeps_values_and_slopes():
    from stylize.motion import motion_curve

    rng = np.random.default_rng(3)
    curve = Curve.from_samples("jawOpen", np.cumsum(rng.normal(0, 0.01, 200)) + 0.5)
    full = motion_curve(curve, 60.0)
    lean = motion_curve(curve, 60.0, curvature=False)
    for name in ("p", "smooth", "slope"):
        np.testing.assert_array_equal(getattr(lean, name), getattr(full, name))
    assert np.all(np.isfinite(full.curvature)) and np.all(np.isnan(lean.curvature))


def test_motion_curves_smoothed_together_equal_each_filtered_alone():
    from scipy.signal import savgol_filter

    from common.errors import ToonfaceError
    from stylize.motion import motion_curves

    rng = np.random.default_rng(8)
    lengths = [200, 200, 57, 200, 6, 57, 9, 31, 31]  # equal lengths are stacked; 6 is too short
    curves = [Curve.from_samples(f"c{i}", np.cumsum(rng.normal(0, 0.02, n))) for i, n in enumerate(lengths)]
    for frames in (5, 7, 9, 15, 21):  # stacked up to 7, one at a time above
        got = motion_curves(curves, 60.0, smooth_frames=frames)
        assert [m.name for m in got] == [c.name for c in curves]
        win = frames | 1
        for c, m in zip(curves, got, strict=True):
            p = c.evaluate(c.times[0] + np.arange(len(c)))
            np.testing.assert_array_equal(m.p, p)
            if p.size > frames:
                for d, have in ((0, m.smooth), (1, m.slope), (2, m.curvature)):
                    np.testing.assert_array_equal(have, savgol_filter(p, win, 3, deriv=d, mode="interp"))
            else:
                np.testing.assert_array_equal(m.slope, np.gradient(p))
    bad = [curves[0], Curve.from_samples("three", np.zeros(3)), Curve.from_samples("two", np.zeros(2))]
    with pytest.raises(ToonfaceError, match="three"):
        motion_curves(bad, 60.0)


def _draw_queries(rng, p, count):
    """Random queries of every kind the kernel meets: short, long (FFT), whole, flat, repeated lengths."""
    n = p.size
    qs = []
    for _ in range(count):
        kind = int(rng.integers(0, 5))
        m = (
            int(rng.integers(3, min(n, 60) + 1))
            if kind < 2
            else int(rng.integers(65, n + 1))
            if n > 65
            else n
        )
        if kind == 2:
            q = np.full(m, float(rng.normal()))  # flat
        elif kind == 3 and qs:
            q = qs[-1][::-1].copy()  # a repeated length
        else:
            q = np.cumsum(rng.normal(size=m)) * 10 ** rng.uniform(-3, 2)
        qs.append(q)
    if rng.random() < 0.3:
        qs.append(p + rng.normal(0, 1e-9, n))  # one window: numpy's BLAS path
    if rng.random() < 0.3:
        qs.append(p[: n // 2].copy())  # an exact match: SSE rounding to 0 or below
    return qs


@pytest.mark.parametrize("offset", ["mean", "start", "none"])
def test_kernel_profiles_equal_the_numpy_form_to_the_bit(offset):
    rng = np.random.default_rng(23)
    for _ in range(40):
        n = int(rng.integers(3, 400))
        p = np.cumsum(rng.normal(size=n)) * 10 ** rng.uniform(-2, 2)
        if rng.random() < 0.15:
            p[: n // 3] = p[0]  # flat windows
        qs = _draw_queries(rng, p, int(rng.integers(1, 30)))
        qs = [q for q in qs if q.size <= n]
        ref = naive.numpy_profiles(p, qs, offset)
        got = distance.profiles(_motion(p), [_query(q) for q in qs], offset=offset)
        for r, g in zip(ref, got, strict=True):
            np.testing.assert_array_equal(g.dist, r)


def test_queries_are_every_new_span_of_every_segment_read_from_its_table():
    from curves.model import Database
    from stylize.queries import TABLE_STEP, make_queries
    from stylize.segmentation import curve_table, segment_dictionary
    from stylize.synthetic import keyed_take

    db = Database([keyed_take("anger", 3, 20), keyed_take("happiness", 2, 12)])
    segs = segment_dictionary(db, "jawOpen", motion_fps=60.0)
    for n_frames, scales in ((400, (0.8, 1.0, 1.25)), (90, (1.0, 1.0001, 0.8)), (7, (1.0,)), (2, (1.0,))):
        got = make_queries(segs, 60.0, n_frames, scales, {})
        want = []
        for sg in segs:
            seen = set()
            for s in scales:
                span = sg.span_frames(60.0, s)
                if span in seen or span + 1 > n_frames or span < 2:
                    continue
                seen.add(span)
                x, y = curve_table(sg.parent, 60.0 / sg.fps / TABLE_STEP)
                want.append(
                    (
                        sg,
                        span,
                        np.interp(sg.sample_times(span) + sg.origin, x, y),
                        span / (sg.duration / sg.fps * 60.0),
                    )
                )
        assert [(q.segment, q.span, q.scale) for q in got] == [w[:2] + w[3:] for w in want]
        for q, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(q.q, w[2])


def test_read_table_is_np_interp():
    from stylize._query_kernel import read_table

    rng = np.random.default_rng(29)
    for _ in range(200):
        g = int(rng.integers(1, 300))
        grid = np.cumsum(rng.choice([1e-13, 0.125, rng.uniform(0, 3)], g)) + rng.normal()
        grid = np.unique(grid)
        table = rng.normal(size=grid.size) * 10 ** rng.uniform(-3, 3)
        if grid.size > 4:
            table[1:4] = table[1]  # flat
        sizes = rng.integers(0, 40, int(rng.integers(1, 8)))
        runs = []
        for k in sizes:
            t = np.sort(rng.uniform(grid[0] - 1, grid[-1] + 1, k))
            if k > 2:
                t[k // 2] = grid[int(rng.integers(0, grid.size))]  # on a grid point
                t[-1] = grid[-1]  # on the last one
                t.sort()
            runs.append(t)
        times = np.concatenate(runs) if runs else np.empty(0)
        first = np.cumsum(sizes) - sizes
        out = np.full(times.size, np.nan)
        read_table(out, times, first, sizes.astype(np.int64), grid, table)
        np.testing.assert_array_equal(out, np.interp(times, grid, table))


def test_spans_over_covered_edges_are_inf_and_the_rest_unchanged():
    rng = np.random.default_rng(41)
    for trial in range(60):
        n = int(rng.integers(10, 300))
        p = np.cumsum(rng.normal(size=n))
        qs = [q for q in _draw_queries(rng, p, int(rng.integers(1, 20))) if q.size <= n]
        queries = [_query(q) for q in qs]
        free = rng.random(n - 1) < rng.choice([0.0, 0.5, 0.9, 1.0])
        if trial % 5 == 0:
            free[:] = True
        whole = distance.profiles(_motion(p), queries)
        part = distance.profiles(_motion(p), queries, free=free)
        cs = np.concatenate([[0], np.cumsum(~free)])
        for w, pr in zip(whole, part, strict=True):
            ok = cs[pr.ends] - cs[pr.starts] == 0
            np.testing.assert_array_equal(pr.dist[ok], w.dist[ok])
            assert np.all(np.isinf(pr.dist[~ok]))
            np.testing.assert_array_equal(pr.starts, w.starts)
            np.testing.assert_array_equal(pr.ends, w.ends)


def test_coverage_finds_the_hopeful_profiles_as_the_numpy_form_did():
    from stylize.coverage import Coverage
    from stylize.queries import Profile

    rng = np.random.default_rng(43)
    for _ in range(100):
        n = int(rng.integers(3, 200))
        cov = Coverage(n, threshold=float(rng.choice([0.05, 0.5, np.inf])))
        cov.used[:] = rng.random(n - 1) < rng.choice([0.0, 0.3, 0.8])
        cov.cs[1:] = np.cumsum(cov.used)
        profs = []
        for _k in range(int(rng.integers(1, 12))):
            span = int(rng.integers(1, n))
            size = int(rng.integers(0, n - span + 1))
            starts = np.sort(rng.choice(n - span, size, replace=False)) if size else np.zeros(0, np.int64)
            dist = rng.random(size).astype(rng.choice([np.float64, np.float32]))
            dist[rng.random(size) < 0.2] = np.inf
            profs.append(Profile(None, starts, starts + span, dist))
        sizes = np.array([pr.dist.size for pr in profs])
        dist = np.concatenate([pr.dist for pr in profs])
        starts = np.concatenate([pr.starts for pr in profs]).astype(np.int64)
        ends = np.concatenate([pr.ends for pr in profs]).astype(np.int64)
        ok = (dist <= cov.threshold) & (cov.cs[ends] - cov.cs[starts] == 0)
        c = np.concatenate([[0], np.cumsum(ok)])
        edges = np.concatenate([[0], np.cumsum(sizes)])
        want = c[edges[1:]] - c[edges[:-1]] > 0
        np.testing.assert_array_equal(cov._eligible_any(profs), want)


def _naive_offer(n, used, groups, threshold, search):
    """The greedy rule one candidate at a time: per group the eligible span of smallest
    (distance, start) (``best``) or (start, distance) (``first``), earlier profiles on ties."""
    used = used.copy()
    picks = []
    for group in groups:
        if used.all():
            break
        best = None
        for pi, (starts, ends, dist) in enumerate(group):
            for s, e, d in zip(starts.tolist(), ends.tolist(), dist.tolist(), strict=True):
                if d <= threshold and not used[s:e].any():
                    key = (d, s) if search == "best" else (s, d)
                    if best is None or key < best[0]:
                        best = (key, pi, s, e)
        if best is not None:
            used[best[2] : best[3]] = True
            picks.append(best[1:])
    return picks


@pytest.mark.parametrize("search", ["best", "first"])
def test_offer_accepts_what_the_greedy_rule_accepts(search):
    from stylize.coverage import Coverage
    from stylize.queries import Profile

    rng = np.random.default_rng(47)
    for _ in range(80):
        n = int(rng.integers(5, 120))
        cov = Coverage(n, threshold=float(rng.choice([0.1, 0.5])), search=search)
        cov.used[:] = rng.random(n - 1) < rng.choice([0.0, 0.3])
        cov.cs[1:] = np.cumsum(cov.used)
        start_used = cov.used.astype(bool)
        profs, groups = [], []
        for _g in range(int(rng.integers(1, 8))):
            seg = ExampleSegment("x", "g", 0, 1, 60.0, Curve("x", [Key(0.0, 0.0), Key(1.0, 1.0)]))
            group = []
            for _k in range(int(rng.integers(1, 4))):
                span = int(rng.integers(1, n))
                starts = np.arange(n - span)
                dist = np.round(rng.random(starts.size), 2)  # ties
                profs.append(Profile(Query(seg, span, np.zeros(span + 1)), starts, starts + span, dist))
                group.append((starts, starts + span, dist))
            groups.append(group)
        want = _naive_offer(n, start_used, groups, cov.threshold, search)
        cov.offer(profs)
        got = [(m.start, m.end) for m in cov.matches]
        assert got == [(s, e) for _, s, e in want]


def test_largest_gap_is_the_longest_uncovered_run():
    from stylize.coverage import Coverage

    rng = np.random.default_rng(59)
    for n in [0, 1, 2, 3, *rng.integers(4, 300, 100).tolist()]:
        cov = Coverage(n, threshold=0.1)
        cov.used[:] = rng.random(cov.used.size) < rng.choice([0.0, 0.2, 0.7, 1.0])
        free = np.concatenate([[0], (cov.used == 0).astype(np.int64), [0]])
        d = np.diff(free)
        runs = np.flatnonzero(d == -1) - np.flatnonzero(d == 1)
        assert cov.largest_gap() == (int(runs.max()) if runs.size else 0)
