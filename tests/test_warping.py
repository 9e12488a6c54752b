"""Curve warping: the paper's endpoint value and tangent constraints (C1 joins), gap bridges."""

from __future__ import annotations

import numpy as np
import pytest

from curves.model import Curve
from stylize.bridging import bridge_gap
from stylize.coverage import cover
from stylize.matchers import distance
from stylize.motion import motion_curve
from stylize.queries import make_queries
from stylize.segmentation import segment_curve
from stylize.synthetic import keyed_take, performance_take
from stylize.warping import assemble, warp_segment


def one_sided_slopes(curve: Curve, t: float, h: float = 1e-5) -> tuple[float, float]:
    """Left and right derivative of the curve's Blender-style evaluation at ``t``."""
    v = curve.evaluate(np.array([t - h, t, t + h]))
    return (v[1] - v[0]) / h, (v[2] - v[1]) / h


def assert_c1_at(curve: Curve, times, scale: float) -> None:
    for t in times:
        left, right = one_sided_slopes(curve, float(t))
        assert abs(left - right) <= 1e-3 * max(abs(left), abs(right)) + 1e-4 * scale, (curve.name, t)


@pytest.fixture(scope="module")
def problem():
    perf = performance_take("happiness", 4, 6.0)
    example = keyed_take("happiness", 5, 20)
    name = "mouthSmileLeft"
    motion = motion_curve(perf[name], perf.fps)
    segs = segment_curve(example[name], k=3, fps=example.fps, motion_fps=perf.fps)
    segs.sort(key=lambda s: -s.duration)
    profs = distance.profiles(motion, make_queries(segs, perf.fps, motion.n, (0.8, 1.0, 1.25)))
    return motion, cover(motion.n, profs, threshold=0.08)


def test_each_warped_segment_meets_the_mocap_with_its_value_and_tangent(problem):
    motion, matches = problem
    assert matches
    for m in matches:
        keys = warp_segment(m, motion)
        assert keys[0].time == m.start and keys[-1].time == m.end
        assert keys[0].value == pytest.approx(motion.smooth[m.start], abs=1e-12)
        assert keys[-1].value == pytest.approx(motion.smooth[m.end], abs=1e-12)
        c = Curve("w", keys)
        # the warped curve's own tangent at its ends is the performer's
        h = 1e-5
        right = (c.evaluate(m.start + h) - c.evaluate(m.start)) / h
        left = (c.evaluate(m.end) - c.evaluate(m.end - h)) / h
        assert right == pytest.approx(motion.slope[m.start], rel=1e-3, abs=1e-5)
        assert left == pytest.approx(motion.slope[m.end], rel=1e-3, abs=1e-5)
        # keys stay in order and inside the span
        t = c.times
        assert np.all(np.diff(t) > 0)


def test_assembled_curve_is_c1_at_every_join_and_every_key(problem):
    motion, matches = problem
    c, kept = assemble(motion, matches, gap_tolerance=0.05)
    assert kept
    assert c.start == 0 and c.end == motion.n - 1
    joins = sorted({m.start for m in kept} | {m.end for m in kept} - {0, motion.n - 1})
    assert joins
    assert_c1_at(c, joins, motion.range)
    assert_c1_at(c, c.times[1:-1], motion.range)
    assert np.all(np.isfinite(c.evaluate(np.arange(motion.n))))


def test_bridges_add_breakdowns_until_within_tolerance():
    perf = performance_take("anger", 2, 4.0)
    motion = motion_curve(perf["jawOpen"], perf.fps)
    keys = bridge_gap(motion, 0, motion.n - 1, gap_tolerance=0.05)
    c = Curve("b", keys)
    dev = np.abs(c.evaluate(np.arange(motion.n)) - motion.smooth)
    # a bridge's intervals are Hermite cubics (weights 1/3), so they are checked on every frame
    assert dev.max() <= 0.05 * motion.range + 1e-9
    assert all(k.breakdown for k in keys[1:-1])
    assert len(bridge_gap(motion, 0, motion.n - 1, None)) == 2


def _numpy_breakdowns(y, sl, a, b, tol):
    """bridge_gap's refinement before its compiled loop: hermite on arrays, np.argmax."""
    from stylize.bridging import hermite

    x, idx, stack = np.arange(y.size, dtype=float), [], [(a, b)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo < 4:
            continue
        f = np.arange(lo + 1, hi)
        h, _ = hermite((x[f] - lo) / (hi - lo), float(hi - lo), y[lo], sl[lo], y[hi], sl[hi])
        dev = np.abs(h - y[f])
        j = int(np.argmax(dev))
        if dev[j] > tol:
            idx.append(int(f[j]))
            stack.extend([(lo, int(f[j])), (int(f[j]), hi)])
    return sorted(idx)


def test_bridge_breakdowns_are_where_the_numpy_loop_put_them():
    from stylize._warping_kernel import breakdown_frames

    rng = np.random.default_rng(37)
    for trial in range(300):
        n = int(rng.integers(5, 400))
        y = np.cumsum(rng.normal(size=n)) * 10 ** rng.uniform(-3, 1)
        if trial % 4 == 0:
            y[: n // 2] = y[0]  # flat: equal deviations
        sl = np.gradient(y) if trial % 3 else np.zeros(n)
        a = int(rng.integers(0, n - 4))
        b = int(rng.integers(a + 4, n))
        tol = float(rng.choice([0.0, 1e-3, 0.05, 1.0])) * max(np.ptp(y), 1e-6)
        assert breakdown_frames(y, sl, a, b, tol).tolist() == _numpy_breakdowns(y, sl, a, b, tol), trial


def test_a_library_bridge_keys_the_turns_flat_and_stays_within_tolerance():
    from stylize.bridging import library_bridge

    perf = performance_take("anger", 2, 4.0)
    motion = motion_curve(perf["jawOpen"], perf.fps)
    tol = 0.05 * motion.range
    keys = library_bridge(motion, 0, motion.n - 1, tol)
    c = Curve("b", keys)
    dev = np.abs(c.evaluate(np.arange(motion.n, dtype=float)) - motion.smooth)
    assert dev.max() <= tol * 1.02  # checked on a table of 8 points per frame
    flat = [k for k in keys[1:-1] if k.in_slope == 0.0 and k.out_slope == 0.0]
    assert flat and all(k.tangent_type == "flat" for k in flat)
    turns = np.flatnonzero(np.diff(np.sign(motion.slope)) != 0)
    for k in flat:  # a flat key sits where the motion turns
        assert np.min(np.abs(turns - k.time)) <= 1
    assert_c1_at(c, c.times[1:-1], motion.range)


def test_flat_artist_keys_stay_flat_and_keys_land_on_whole_frames(problem):
    motion, matches = problem
    for m in matches:
        src = m.segment.keys
        keys = warp_segment(m, motion, keep_flat=True, whole_frames=True)
        for k_src, k in zip(src[1:-1], keys[1:-1], strict=True):
            if k_src.in_slope == 0.0 and k_src.out_slope == 0.0:
                assert k.in_slope == 0.0 and k.out_slope == 0.0
        if all(float(k.time).is_integer() for k in src):
            inner = [k.time for k in keys[1:-1]]
            moved = [t for t in inner if not float(t).is_integer()]
            assert len(moved) <= len(inner) // 2  # only where rounding would collide
        assert np.all(np.diff([k.time for k in keys]) > 0)


def test_max_miss_drops_matches_that_stray(problem):
    motion, matches = problem
    _, kept = assemble(motion, matches, gap_tolerance=0.05, reject=None, max_miss=None)
    _, guarded = assemble(motion, matches, gap_tolerance=0.05, reject=None, max_miss=0.02 * motion.range)
    assert len(guarded) < len(kept)
    for m in guarded:
        w = Curve("w", warp_segment(m, motion)).evaluate(np.arange(m.start, m.end + 1.0))
        assert np.abs(w - motion.smooth[m.start : m.end + 1]).max() <= 0.02 * motion.range * 1.05
