"""HMM-Viterbi matcher: the banded batch Viterbi against the full O(n M^2) one (tests/naive/viterbi.py)."""

from __future__ import annotations

import numpy as np

from stylize.matchers import hmm
from tests.naive import viterbi as naive
from tests.test_matchers_distance import _motion, _query


def _random_problem(rng, m, n):
    p = np.cumsum(rng.normal(size=m))
    phi_p = rng.normal(size=(m, 3))
    q = np.cumsum(rng.normal(size=n))
    phi_q = rng.normal(size=(n, 3))
    return phi_p, p, phi_q, q


def test_full_band_is_the_exact_viterbi():
    rng = np.random.default_rng(4)
    for _ in range(5):
        m = int(rng.integers(8, 30))
        chains = [_random_problem(rng, m, int(rng.integers(2, 8))) for _ in range(3)]
        phi_p, p = chains[0][0], chains[0][1]
        phi_q = [c[2] for c in chains]
        q = [c[3] for c in chains]
        lam = rng.uniform(0.3, 3, size=3)
        cost, start, back = hmm.viterbi_batch(phi_p, p, phi_q, q, lam, band=m - 1)
        for s in range(3):
            ref_cost, ref_paths = naive.viterbi(phi_p, p, phi_q[s], q[s], lam[s])
            np.testing.assert_allclose(cost[s], ref_cost, rtol=1e-12, atol=1e-12)
            for end in range(m):
                if ref_paths[end] is None:
                    assert not np.isfinite(cost[s][end])
                    continue
                assert list(back(s, end)) == ref_paths[end]
                assert start[s][end] == ref_paths[end][0]


def test_a_narrow_band_costs_no_less_and_paths_are_monotonic():
    rng = np.random.default_rng(9)
    phi_p, p, phi_q, q = _random_problem(rng, 40, 10)
    full, _, _ = hmm.viterbi_batch(phi_p, p, [phi_q], [q], np.ones(1), band=39)
    narrow, start, back = hmm.viterbi_batch(phi_p, p, [phi_q], [q], np.ones(1), band=3)
    assert np.all(narrow[0] >= full[0] - 1e-12)
    for end in np.flatnonzero(np.isfinite(narrow[0])):
        path = back(0, int(end))
        d = np.diff(path)
        assert np.all((d >= 1) & (d <= 3)) and path[0] == start[0][end]


def test_profiles_find_a_planted_stretched_copy():
    rng = np.random.default_rng(2)
    t = np.linspace(0, 1, 41)
    q = np.sin(2 * np.pi * t) * 0.5  # the example segment, 40 frames
    p = np.cumsum(rng.normal(0, 0.01, 200))
    planted = np.sin(2 * np.pi * np.linspace(0, 1, 61)) * 0.5  # stretched 1.5x, at frame 100
    p[100:161] = planted + p[100]
    p[161:] += planted[-1]
    motion = _motion(p)
    pr = hmm.profiles(motion, [_query(q)], band=4, hmm_step=2, feature_frames=4.0, lam=1.0)[0]
    end = int(np.argmin(pr.dist))
    assert abs(end - 160) <= 2 and abs(int(pr.starts[end]) - 100) <= 2
    tau, frames = pr.time_map(end)
    assert np.all(np.diff(frames) > 0) and np.all(np.diff(tau) > 0)


def test_float32_costs_agree_with_float64():
    rng = np.random.default_rng(12)
    phi_p, p, phi_q, q = _random_problem(rng, 120, 30)
    c64, s64, b64 = hmm.viterbi_batch(phi_p, p, [phi_q], [q], np.ones(1), band=4)
    c32, s32, b32 = hmm.viterbi_batch(phi_p, p, [phi_q], [q], np.ones(1), band=4, dtype=np.float32)
    ok = np.isfinite(c64[0])
    np.testing.assert_allclose(c32[0][ok], c64[0][ok], rtol=1e-5)
    end = int(np.argmin(c64[0]))
    assert int(np.argmin(c32[0])) == end and list(b32(0, end)) == list(b64(0, end))
    assert s32[0][end] == s64[0][end]


def test_a_bound_drops_only_paths_that_cannot_come_within_it():
    rng = np.random.default_rng(21)
    phi_p, p, _, _ = _random_problem(rng, 60, 2)
    chains = [_random_problem(rng, 60, int(rng.integers(3, 20))) for _ in range(8)]
    phi_q, q = [c[2] for c in chains], [c[3] for c in chains]
    lam = rng.uniform(0.5, 2, size=8)
    free, fs, fb = hmm.viterbi_batch(phi_p, p, phi_q, q, lam, band=4)
    best = np.array([c.min() for c in free])
    bound = np.where(np.arange(8) % 2 == 0, best * 1.01, best * 0.9)  # even chains can meet it, odd cannot
    cost, start, back = hmm.viterbi_batch(phi_p, p, phi_q, q, lam, band=4, bound=bound)
    for s in range(8):
        if s % 2 == 0:
            within = free[s] <= bound[s]
            np.testing.assert_array_equal(cost[s][within], free[s][within])
            # beyond the bound a state's cost is the same or inf (a pruned path), never another value
            beyond = cost[s][~within]
            assert np.all(~np.isfinite(beyond) | (beyond == free[s][~within]))
            assert np.all(cost[s][~within] > bound[s])
            ok = np.flatnonzero(within)
            assert ok.size and all(start[s][e] == fs[s][e] for e in ok)
            assert all(list(back(s, int(e))) == list(fb(s, int(e))) for e in ok)
        else:
            assert not np.any(cost[s] <= bound[s])


def test_lock_step_of_several_motion_curves_equals_one_at_a_time():
    rng = np.random.default_rng(31)
    requests = []
    for m in (90, 140, 60):
        p = np.cumsum(rng.normal(0, 0.05, m))
        motion = _motion(p)
        queries = [_query(np.cumsum(rng.normal(0, 0.05, int(rng.integers(8, 40))))) for _ in range(5)]
        queries.append(_query(p[20:50] + rng.normal(0, 0.01, 30)))  # a near copy that passes
        free = np.ones(m - 1, dtype=bool)
        free[m // 3 : m // 2] = False  # a covered run: states compacted, jumps broken
        kw = {"band": 4, "hmm_step": 2, "feature_frames": 4.0, "threshold": 0.3, "free": free}
        requests.append((motion, queries, kw))
    many = hmm.profiles_many(requests)
    seen = 0
    for (motion, queries, kw), got in zip(requests, many, strict=True):
        alone = hmm.profiles(motion, queries, **kw)
        assert len(got) == len(alone) == len(queries)
        for a, b in zip(alone, got, strict=True):
            ok = a.dist <= kw["threshold"]
            # within the threshold: the same to the bit; beyond it a chain may be dropped
            # at another node (inf instead of a value the coverage cannot accept)
            assert np.array_equal(ok, b.dist <= kw["threshold"])
            assert np.array_equal(a.dist[ok], b.dist[ok])
            assert np.array_equal(a.starts[ok], b.starts[ok])
            for e in np.flatnonzero(ok):
                seen += 1
                ta, fa = a.time_map(int(e))
                tb, fb = b.time_map(int(e))
                assert np.array_equal(ta, tb) and np.array_equal(fa, fb)
    assert seen > 0


def test_nearest_distances_equal_brute_force():
    from stylize.matchers._viterbi_kernel import nearest_distances

    rng = np.random.default_rng(5)
    for m in (1, 2, 7, 60):
        pts = np.round(rng.normal(size=(m, 3)), 1)  # rounded: ties in the sweep coordinate
        pts[: m // 3, 0] = 0.5  # a run of equal first coordinates
        qs = np.concatenate([np.round(rng.normal(size=(40, 3)), 1), pts[:3]])  # some exact hits
        brute = np.sqrt(((qs[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
        np.testing.assert_allclose(nearest_distances(pts, qs), brute, rtol=1e-14, atol=0)


def test_compiled_recursion_equals_the_numpy_form_to_the_bit():
    from tests.naive import viterbi_numpy

    rng = np.random.default_rng(44)
    for trial in range(12):
        dtype = np.float32 if trial % 3 else np.float64
        K = int(rng.integers(1, 4))
        ms = [int(rng.integers(2, 60)) for _ in range(K)]
        # odd trials on a grid of quarters (exact in binary): many equal costs, so ties decide paths
        coarse = trial % 2 == 1

        def grid(x, coarse=coarse):
            return np.round(x * 4) / 4 if coarse else x

        ps = [grid(np.cumsum(rng.normal(0, 0.3, m))) for m in ms]
        phi_ps = [grid(rng.normal(size=(m, 3))) for m in ms]
        breaks = [(rng.random(m - 1) < 0.1) if m > 1 else None for m in ms]
        S = int(rng.integers(1, 8))
        mot = rng.integers(0, K, S)
        q = [grid(np.cumsum(rng.normal(0, 0.3, int(rng.integers(1, 25))))) for _ in range(S)]
        phi_q = [grid(rng.normal(size=(x.size, 3))) for x in q]
        lam = np.ones(S) if coarse else rng.uniform(0.3, 3, S)  # lambda 1 keeps the grid's ties
        band = int(rng.integers(1, 9))
        args = (phi_ps, ps, mot, phi_q, q, lam, band, dtype, breaks)
        got_c, got_s, got_b = hmm.viterbi_multi(*args)
        ref_c, ref_s, ref_b = viterbi_numpy.viterbi_multi(*args)
        for s in range(S):
            assert got_c[s].dtype == ref_c[s].dtype
            np.testing.assert_array_equal(got_c[s], ref_c[s])
            ends = np.flatnonzero(np.isfinite(ref_c[s]))
            np.testing.assert_array_equal(got_s[s][ends], ref_s[s][ends])
            for e in ends:
                np.testing.assert_array_equal(got_b(s, int(e)), ref_b(s, int(e)))
        bound = np.array([np.nanmin(np.where(np.isfinite(c), c, np.nan), initial=np.inf) for c in ref_c])
        bound = np.where(np.isfinite(bound), bound * rng.uniform(0.9, 1.3, S), 1.0)
        got_c, got_s, got_b = hmm.viterbi_multi(*args, bound)
        for s in range(S):
            within = ref_c[s] <= bound[s]
            np.testing.assert_array_equal(got_c[s][within], ref_c[s][within])
            assert not np.any(got_c[s][~within] <= bound[s])
            for e in np.flatnonzero(within):
                assert got_s[s][e] == ref_s[s][e]
                np.testing.assert_array_equal(got_b(s, int(e)), ref_b(s, int(e)))
