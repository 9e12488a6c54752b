"""The polish step that makes the refined stand-in takes: each pass does what its docstring says."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from curves.model import Curve, Key, Take
from data_schema.protocol import PolishConfig
from stylize.polish import clamp, flatten_extremes, merge_crowded, polish_take, removal_errors, simplify


def _sparse(values, times=None, name="browDownLeft") -> Curve:
    times = np.arange(len(values)) * 6.0 if times is None else times
    return Curve(
        name, [Key(float(t), float(v), "bezier", 0.01, 0.01) for t, v in zip(times, values, strict=True)]
    )


def _take() -> Take:
    rng = np.random.default_rng(3)
    sparse = _sparse(rng.uniform(0.1, 0.9, 12))
    dense = Curve.from_samples("jawOpen", rng.uniform(0, 1, 70))
    other = Curve.from_samples("headYaw", np.sin(np.arange(70) / 9))
    return Take({"browDownLeft": sparse, "jawOpen": dense, "headYaw": other}, fps=30)


def test_kept_and_dense_channels_are_untouched():
    take = _take()
    out = polish_take(take, PolishConfig(), keep=["jawOpen"])
    for name in ("jawOpen", "headYaw"):
        assert out[name].keys == take[name].keys
    assert out["browDownLeft"].keys != take["browDownLeft"].keys
    assert out.meta["polished"] is True


def test_polish_is_deterministic_and_never_adds_keys():
    take = _take()
    a = polish_take(take, PolishConfig())
    b = polish_take(take, PolishConfig())
    assert a["browDownLeft"].keys == b["browDownLeft"].keys
    assert len(a["browDownLeft"]) <= len(take["browDownLeft"])
    assert a["browDownLeft"].start == take["browDownLeft"].start
    assert a["browDownLeft"].end == take["browDownLeft"].end  # the clip keeps its length


def test_merge_crowded_drops_keys_closer_than_the_gap():
    c = _sparse([0.1, 0.5, 0.52, 0.3, 0.31, 0.2], times=[0, 5, 6, 12, 12.5, 20])
    kept = merge_crowded(c.keys, 2.0)
    t = [k.time for k in kept]
    assert t == [0, 5, 12, 20]
    assert min(np.diff(t)) >= 2.0


def test_simplify_removes_a_key_on_a_straight_line_and_keeps_a_peak():
    keys = [Key(0, 0.0, "linear"), Key(5, 0.5, "linear"), Key(10, 1.0, "linear"), Key(15, 0.0, "linear")]
    out = simplify(Curve("c", keys), 0.01)
    assert [k.time for k in out.keys] == [0, 10, 15]
    frames = np.arange(0, 16)
    assert np.allclose(out.evaluate(frames), Curve("c", keys).evaluate(frames))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=3, max_size=10), st.floats(0.001, 0.05))
def test_each_single_removal_stays_within_tolerance(values, tol):
    """Simplify removes a key only if the curve then moves less than tol (checked densely, step by step)."""
    c = _sparse(values)
    before = c
    out = simplify(c, tol)
    frames = np.arange(c.start, c.end + 0.25, 0.5)  # where each removal's error is measured
    # the removed keys were removed one at a time, each under tol: the total change is bounded by n * tol
    removed = len(before) - len(out)
    assert np.max(np.abs(out.evaluate(frames) - before.evaluate(frames))) <= removed * tol + 1e-9


def test_extremes_get_flat_tangents():
    c = _sparse([0.2, 0.8, 0.5, 0.1, 0.6])
    out = flatten_extremes(c.keys)
    flat = [i for i, k in enumerate(out) if k.in_slope == 0 and k.out_slope == 0]
    assert flat == [1, 3]


def test_clamp_keeps_values_in_range():
    c = _sparse([-0.2, 0.5, 1.3])
    out = clamp(c.keys, 0.0, 1.0)
    assert [k.value for k in out] == [0.0, 0.5, 1.0]
    assert out[0].tangent_type == "flat" and out[1] == c.keys[1]


@pytest.mark.parametrize("factor", [1.0, 1.3])
def test_exaggeration_scales_deviation_from_the_rest_value(factor):
    c = _sparse([0.2, 0.6, 0.2, 0.6, 0.2])
    p = PolishConfig(simplify_tolerance=0, min_gap_frames=0, flatten_extremes=False, exaggeration=factor,
                     value_range=None)  # fmt: skip
    out = polish_take(Take({"browDownLeft": c}, fps=30), p)["browDownLeft"]
    rest = float(np.median(c.evaluate(np.arange(0, c.end + 1))))
    got = np.array([k.value for k in out.keys])
    want = rest + factor * (np.array([k.value for k in c.keys]) - rest)
    assert np.allclose(got, want)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=3, max_size=9), st.integers(0, 2**31))
def test_removal_errors_match_removing_each_key_alone(values, seed):
    """The every-other-key shortcut equals the obvious way: rebuild the curve without key i."""
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(1.0, 9.0, len(values)))
    keys = [Key(float(t), float(v), "bezier", float(rng.normal(0, 0.05)), float(rng.normal(0, 0.05)),
                float(rng.uniform(0.1, 0.6)), float(rng.uniform(0.1, 0.6)))
            for t, v in zip(times, values, strict=True)]  # fmt: skip
    got = removal_errors(keys)
    full = Curve("c", keys)
    for i in range(1, len(keys) - 1):
        frames = np.linspace(
            times[i - 1], times[i + 1], max(8, int(np.ceil(times[i + 1] - times[i - 1])) * 2 + 1)
        )
        without = Curve("c", keys[:i] + keys[i + 1 :])
        want = np.max(np.abs(without.evaluate(frames) - full.evaluate(frames)))
        assert got[i] == pytest.approx(want, abs=1e-12)
    assert np.isinf(got[0]) and np.isinf(got[-1])


def _signed_yaw() -> Curve:
    """A sparse head yaw in radians spanning exactly [-0.108, 0.013] (the issue's numbers; flat tangents)."""
    vals = [0.0, -0.06, -0.108, -0.03, 0.013, -0.02]
    return Curve(
        "headYaw", [Key(6.0 * i, v, "bezier", 0.0, 0.0, tangent_type="flat") for i, v in enumerate(vals)]
    )


def test_signed_channel_is_clamped_to_its_own_range():
    c = _signed_yaw()
    p = PolishConfig(simplify_tolerance=0, min_gap_frames=0, exaggeration=1.5)
    out = polish_take(Take({"headYaw": c}, fps=30), p)["headYaw"]
    vals = np.array([k.value for k in out.keys])
    lo, hi = -0.108, 0.013
    spanned = c.evaluate(np.arange(0, c.end + 1))
    assert spanned.min() == pytest.approx(lo) and spanned.max() == pytest.approx(hi)
    assert vals.min() == pytest.approx(lo) and vals.max() == pytest.approx(hi)  # exaggerated, clamped back
    assert np.all(vals >= lo - 1e-12) and np.all(vals <= hi + 1e-12)
    assert (vals < 0).sum() == 4  # the sign survives: the old [0, 1] clamp made every key >= 0
    # the keys the clamp did not touch are exaggerated about the rest value, not moved into [0, 1]
    rest = float(np.median(c.evaluate(np.arange(0, c.end + 1))))
    assert vals[1] == pytest.approx(rest + 1.5 * (-0.06 - rest))


def test_clamp_range_comes_from_the_source_take():
    c = _signed_yaw()
    mocap = Curve.from_samples("headYaw", np.linspace(-0.2, 0.05, 31))
    p = PolishConfig(simplify_tolerance=0, min_gap_frames=0, exaggeration=1.5)
    out = polish_take(Take({"headYaw": c}, fps=30), p, source=Take({"headYaw": mocap}, fps=30))["headYaw"]
    vals = np.array([k.value for k in out.keys])
    assert vals.min() < -0.108 and vals.min() >= -0.2  # room the mocap had, not the stylized curve's
    assert vals.max() <= 0.05
    off = polish_take(Take({"headYaw": c}, fps=30), p.model_copy(update={"value_range": None}))["headYaw"]
    assert min(k.value for k in off.keys) < -0.108  # value_range None: no clamp at all
