"""Segmentation: the dictionary of example segments (paper, "Example Curve Segmentation")."""

from __future__ import annotations

import numpy as np
import pytest

from common.errors import ToonfaceError
from curves.model import Curve, Database, Key
from stylize.segmentation import ExampleSegment, curve_table, sample_curve, segment_curve, segment_dictionary
from stylize.synthetic import keyed_take


@pytest.fixture(scope="module")
def example():
    return keyed_take("anger", 3, 20)


def test_segments_keep_their_keys_rebased_to_zero(example):
    c = example["browDownLeft"]
    segs = segment_curve(c, k=3, fps=30)
    assert segs[0].first == 0 and segs[0].last == len(c) - 1  # the whole curve first
    for s in segs:
        assert s.n_keys >= 3
        assert s.keys[0].time == 0.0
        orig = c.keys[s.first : s.last + 1]
        assert [k.time - orig[0].time for k in orig] == [k.time for k in s.keys]
        assert [k.value for k in orig] == [k.value for k in s.keys]
        assert [(k.in_slope, k.out_slope, k.tangent_type) for k in orig] == [
            (k.in_slope, k.out_slope, k.tangent_type) for k in s.keys
        ]


def test_children_partition_their_parent_at_a_shared_key(example):
    c = example["jawOpen"]
    k = 3
    segs = segment_curve(c, k=k, fps=30)
    spans = {(s.first, s.last) for s in segs}
    for lo, hi in spans:
        kids = [(a, b) for a, b in spans if a == lo and b < hi]
        if hi - lo + 1 >= 2 * k - 1:
            (_a, b) = max(kids)  # the left child
            assert (b, hi) in spans
        else:
            assert not kids


def test_salient_split_is_at_the_key_farthest_from_the_chord():
    v = [0.0, 0.1, 0.2, 0.9, 0.4, 0.5, 0.6]
    c = Curve("x", [Key(float(i * 4), val) for i, val in enumerate(v)])
    segs = segment_curve(c, k=2, split="salient")
    assert (segs[1].first, segs[1].last) == (0, 3)
    mid = segment_curve(c, k=2, split="middle")
    assert (mid[1].first, mid[1].last) == (0, 3)  # (0+6)//2 as well; now make them differ
    v2 = [0.0, 0.9, 0.2, 0.3, 0.4, 0.5, 0.6]
    c2 = Curve("x", [Key(float(i * 4), val) for i, val in enumerate(v2)])
    assert (segment_curve(c2, k=2)[1].first, segment_curve(c2, k=2)[1].last) == (0, 1)
    assert segment_curve(c2, k=2, split="middle")[1].last == 3


def test_dictionary_is_longest_first_and_filters_emotion():
    db = Database([keyed_take("anger", 1, 8), keyed_take("happiness", 1, 8)])
    segs = segment_dictionary(db, "mouthSmileLeft", k=3)
    d = [s.seconds() for s in segs]
    assert d == sorted(d, reverse=True)
    assert {s.source for s in segs} == {"example-anger-1", "example-happiness-1"}
    only = segment_dictionary(db, "mouthSmileLeft", k=3, emotion="happiness")
    assert {s.source for s in only} == {"example-happiness-1"}


def test_bad_k_and_short_curves_are_project_errors():
    c = Curve("x", [Key(0.0, 0.0), Key(5.0, 1.0)])
    with pytest.raises(ToonfaceError, match="fewer than"):
        segment_curve(c, k=3)
    with pytest.raises(ToonfaceError, match="at least 2"):
        segment_curve(c, k=1)
    db = Database([Take_of(c)])
    assert segment_dictionary(db, "x", k=3, skip_short=True) == []


def Take_of(c):
    from curves.model import Take

    return Take({c.name: c}, fps=30)


def test_table_of_folding_and_mixed_intervals_agrees_with_the_model():
    # handles overlapping in time (x(u) folds back: Blender takes the first crossing),
    # a constant and a linear interval
    c = Curve(
        "x",
        [
            Key(0.0, 0.0, "bezier", 0.0, 3.0, 0.33, 0.9),
            Key(4.0, 1.0, "constant", -2.0, 0.0, 0.9),
            Key(6.0, 0.5, "linear"),
            Key(9.0, 0.2, "bezier", 0.1, 0.1),
            Key(12.0, 0.0),
        ],
    )
    t = np.linspace(-1, 13, 20001)
    x, y = curve_table(c, 256)
    err = np.abs(np.interp(t, x, y) - c.evaluate(t))
    near_step = np.abs(t - 6.0) < 0.01
    assert err[~near_step].max() < 2e-3


def test_fast_sampling_agrees_with_the_model_evaluation(example):
    rng = np.random.default_rng(0)
    for name in ("eyeBlinkLeft", "headYaw", "mouthSmileRight"):
        c = example[name]
        t = rng.uniform(c.start - 2, c.end + 2, 3000)
        ref = c.evaluate(t)
        assert np.abs(sample_curve(c, t) - ref).max() < 1e-9
        x, y = curve_table(c, 32)
        assert np.all(np.diff(x) > 0)
        assert np.abs(np.interp(t, x, y) - ref).max() < 1e-3 * max(np.ptp(c.values), 1e-3)


def _numpy_curve_table(curve, per_frame):
    """curve_table's numpy form before its compiled loops (the model's bezier_point on arrays)."""
    from curves.model import INTERPOLATIONS, bezier_point

    kt, kv = curve.times, curve.values
    n = len(curve)
    interp = np.array([INTERPOLATIONS.index(k.interpolation) for k in curve.keys[:-1]])
    d = np.diff(kt)
    count = np.where(interp == 2, np.maximum(1, np.ceil(d * per_frame)).astype(np.int64), 1 + (interp == 0))
    seg = np.repeat(np.arange(n - 1), count)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    u = (np.arange(seg.size) - first[seg]) / count[seg]
    t0, t1, v0, v1, dd = kt[seg], kt[seg + 1], kv[seg], kv[seg + 1], d[seg]
    a = np.minimum(np.array([k.out_weight for k in curve.keys])[seg], 1.0) * dd
    b = np.minimum(np.array([k.in_weight for k in curve.keys])[seg + 1], 1.0) * dd
    s_out = np.array([k.out_slope for k in curve.keys])[seg]
    s_in = np.array([k.in_slope for k in curve.keys])[seg + 1]
    x = bezier_point(np.stack([t0, t0 + a, t1 - b, t1]), u)
    y = bezier_point(np.stack([v0, v0 + s_out * a, v1 - s_in * b, v1]), u)
    it = interp[seg]
    x = np.where(it == 2, x, np.where(u > 0, np.nextafter(t1, t0), t0))
    y = np.where(it == 2, y, v0)
    x, y = np.concatenate([x, kt[-1:]]), np.concatenate([y, kv[-1:]])
    keep = np.concatenate([[True], x[1:] > np.maximum.accumulate(x)[:-1]])
    return x[keep], y[keep]


def _random_curve(rng, n):
    """Keys of every interpolation, weights past 1 (folds of x(u)), flat runs, slopes up to 1e3."""
    t = np.cumsum(rng.uniform(0.05, 20.0, n))
    v = rng.normal(size=n) * 10 ** rng.uniform(-3, 2)
    if n > 3:
        v[1:3] = v[1]  # a hold
    interp = rng.choice(["bezier", "bezier", "bezier", "linear", "constant"], n)
    return Curve(
        "r",
        [
            Key(
                float(t[i]),
                float(v[i]),
                str(interp[i]),
                float(rng.normal() * 10 ** rng.uniform(-2, 3)),
                float(rng.normal() * 10 ** rng.uniform(-2, 3)),
                float(rng.choice([0.0, 1 / 3, rng.uniform(0, 2.5)])),
                float(rng.choice([0.0, 1 / 3, rng.uniform(0, 2.5)])),
            )
            for i in range(n)
        ],
    )


def test_curve_table_equals_its_numpy_form_to_the_bit(example):
    rng = np.random.default_rng(17)
    curves = [example[n] for n in example.channels] + [
        _random_curve(rng, int(rng.integers(2, 60))) for _ in range(80)
    ]
    for c in curves:
        for per_frame in (16.0, 8.0, 2.5, 0.01):
            got, want = curve_table(c, per_frame), _numpy_curve_table(c, per_frame)
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])


def test_span_table_is_span_frames_of_every_segment_and_scale(example):
    from stylize.segmentation import span_table

    segs = segment_dictionary(Database([example]), "jawOpen", motion_fps=60.0)
    # halves exactly: 0.5 frames at 60 fps rounds to even in both
    segs.append(ExampleSegment("x", "half", 0, 1, 24.0, Curve("x", [Key(0.0, 0.0), Key(2.5, 1.0)])))
    for fps, scales in ((60.0, (0.8, 1.0, 1.25)), (59.94, (1.0,)), (24.0, (0.25, 0.5, 3.7, 4.0))):
        got = span_table(segs, fps, scales)
        want = [[sg.span_frames(fps, s) for s in scales] for sg in segs]
        assert got.tolist() == want


def test_segment_origin_and_duration_are_its_key_times(example):
    c = example["jawOpen"]
    for sg in segment_curve(c, k=3, fps=30):
        assert sg.origin == c.keys[sg.first].time
        assert sg.duration == c.keys[sg.last].time - c.keys[sg.first].time


def _python_segments(t, v, k, split):
    """segment_curve's cuts before its compiled loop: Python floats below 32 candidates, numpy above."""
    out, stack = [], [(0, t.size - 1)]
    while stack:
        lo, hi = stack.pop()
        out.append((lo, hi))
        if hi - lo + 1 < 2 * k - 1:
            continue
        a, b = lo + k - 1, hi - k + 1
        if split == "middle":
            s = (lo + hi) // 2 if a <= (lo + hi) // 2 <= b else a
        elif b - a < 32:
            tl, vl, rise, run = float(t[lo]), float(v[lo]), float(v[hi] - v[lo]), float(t[hi] - t[lo])
            best, s = -1.0, a
            for i in range(a, b + 1):
                dev = abs(float(v[i]) - (vl + rise * (float(t[i]) - tl) / run))
                if dev > best:
                    best, s = dev, i
        else:
            idx = np.arange(a, b + 1)
            dev = np.abs(v[idx] - (v[lo] + (v[hi] - v[lo]) * (t[idx] - t[lo]) / (t[hi] - t[lo])))
            s = int(idx[np.argmax(dev)])
        stack.append((s, hi))
        stack.append((lo, s))
    return out


def test_segment_curve_cuts_where_the_python_form_did():
    rng = np.random.default_rng(31)
    for trial in range(150):
        n = int(rng.integers(2, 400))
        t = np.cumsum(rng.uniform(0.1, 5.0, n))
        kind = trial % 3
        v = (
            np.cumsum(rng.normal(size=n))
            if kind == 0
            else np.round(rng.normal(size=n), 1)  # many equal deviations
            if kind == 1
            else 0.5 * t  # on the chord: every deviation ~0
        )
        c = Curve("x", [Key(float(a), float(b)) for a, b in zip(t, v, strict=True)])
        for k in (2, 3, 5):
            if n < k:
                continue
            for split in ("salient", "middle"):
                got = [(s.first, s.last) for s in segment_curve(c, k=k, split=split, fps=30.0)]
                assert got == _python_segments(t, v, k, split), (trial, k, split)
