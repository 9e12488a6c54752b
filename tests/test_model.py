"""The curve model: exact Bezier evaluation, handles, validation.

``rich_curve`` (every tangent type the formats know, weighted tangents, a
breakdown, step and linear segments) is shared by the format round-trip tests.
"""

from __future__ import annotations

import numpy as np
import pytest

from common.errors import ToonfaceError
from curves.model import NONWEIGHTED, Curve, Key, Take


def rich_curve(name: str = "jawOpen") -> Curve:
    """A curve with every tangent type, weighted tangents and all interpolations.

    Tangents that do not shape the curve (the sides of linear and constant
    segments) hold what Maya and glTF would store there (the secant slope,
    weight 1/3, out slope 0 before a step) so that every format's round trip
    can be compared key for key.
    """
    return Curve(
        name,
        [
            Key(0.0, 0.0, "bezier", 0.0, 0.0, NONWEIGHTED, NONWEIGHTED, "flat"),
            Key(6.0, 0.8, "bezier", 0.05, 0.05, 0.25, 0.5, "aligned"),
            Key(10.0, 0.3, "bezier", -0.2, 0.1, 0.6, 0.2, "free", breakdown=True),
            Key(13.5, 0.45, "bezier", 0.0375, 0.0375, NONWEIGHTED, NONWEIGHTED, "auto_clamped"),
            Key(18.0, 0.6, "linear", 0.0, -0.5 / 3, NONWEIGHTED, NONWEIGHTED, "vector"),
            Key(21.0, 0.1, "constant", -0.5 / 3, 0.0, NONWEIGHTED, NONWEIGHTED, "step"),
            Key(25.0, -0.25, "bezier", 0.0, 0.125, 0.1, 0.9, "linear"),
            Key(31.0, 0.5, "bezier", 0.3, 0.0, 0.45, NONWEIGHTED, "free"),
        ],
    )


def rich_take() -> Take:
    other = Curve("headYaw", [k.shifted(dt=2.0, dv=-0.1) for k in rich_curve().keys])
    return Take.from_curves([rich_curve(), other], fps=24.0, rig="test", meta={"emotion": "anger"})


def naive_bezier(p0, p1, p2, p3, t, n=400001):
    """Sample the Bezier densely in u; the value at the first u reaching t (obviously right, slow)."""
    u = np.linspace(0.0, 1.0, n)
    b = [(1 - u) ** 3, 3 * (1 - u) ** 2 * u, 3 * (1 - u) * u**2, u**3]
    x = sum(w * p[0] for w, p in zip(b, (p0, p1, p2, p3), strict=True))
    y = sum(w * p[1] for w, p in zip(b, (p0, p1, p2, p3), strict=True))
    out = []
    for ti in np.atleast_1d(t):
        j = int(np.argmax(x >= ti))
        j = max(j, 1)
        f = (ti - x[j - 1]) / (x[j] - x[j - 1]) if x[j] != x[j - 1] else 0.0
        out.append(y[j - 1] + f * (y[j] - y[j - 1]))
    return np.array(out)


def test_bezier_matches_dense_sampling():
    c = rich_curve()
    left, right = c.handles()
    for i in (0, 1, 2, 3, 6):  # the bezier segments (1 and 6 have handles overlapping in time)
        t0, t1 = c.keys[i].time, c.keys[i + 1].time
        tt = np.linspace(t0, t1, 17)[1:-1]
        p0 = np.array([t0, c.keys[i].value])
        p3 = np.array([t1, c.keys[i + 1].value])
        h1 = np.subtract(right[i], p0)
        h2 = np.subtract(left[i + 1], p3)
        # a handle reaching past the other key is shortened to the interval (Blender 5)
        h1 = h1 * min(1.0, (t1 - t0) / abs(h1[0])) if h1[0] else h1
        h2 = h2 * min(1.0, (t1 - t0) / abs(h2[0])) if h2[0] else h2
        ref = naive_bezier(p0, p0 + h1, p3 + h2, p3, tt)
        np.testing.assert_allclose(c.evaluate(tt), ref, atol=1e-7)


def test_keys_interpolate_through_key_values_and_hold_outside():
    c = rich_curve()
    np.testing.assert_allclose(c.evaluate(c.times), c.values, atol=1e-12)
    assert c.evaluate(-5.0) == c.keys[0].value
    assert c.evaluate(99.0) == c.keys[-1].value
    # constant segment holds the left key's value; linear is a straight line
    assert c.evaluate(23.9) == pytest.approx(0.1)
    assert c.evaluate(19.5) == pytest.approx(0.6 + (0.1 - 0.6) * 0.5)


def test_overlapping_handles_take_the_first_crossing():
    # handles each within the interval but together longer than it: x(u) folds back
    c = Curve("x", [Key(0, 0, "bezier", 0, 1.0, 1 / 3, 0.9), Key(10, 1, "bezier", 1.0, 0, 0.8, 1 / 3)])
    t = np.linspace(0, 10, 201)[1:-1]
    ref = naive_bezier((0, 0), (9, 9), (2, -7), (10, 1), t)
    np.testing.assert_allclose(c.evaluate(t), ref, atol=1e-6)
    # a handle past the next key is cut back to the interval, keeping its slope
    long = Curve("y", [Key(0, 0, "bezier", 0, 0.5, 1 / 3, 1.6), Key(10, 1, "bezier", 0, 0, 1 / 3, 1 / 3)])
    cut = Curve("y", [Key(0, 0, "bezier", 0, 0.5, 1 / 3, 1.0), Key(10, 1, "bezier", 0, 0, 1 / 3, 1 / 3)])
    np.testing.assert_allclose(long.evaluate(t), cut.evaluate(t), atol=1e-14)


@pytest.mark.parametrize(
    "keys, what",
    [
        ([Key(0, 0), Key(0, 1)], "does not come after"),
        ([Key(1, 0), Key(0, 1)], "does not come after"),
        ([Key(0, float("nan"))], "non-finite value"),
        ([Key(float("inf"), 0)], "non-finite time"),
        ([Key(0, 0, out_weight=-0.1)], "negative tangent weight"),
        ([Key(0, 0, "cubic")], "unknown interpolation"),  # type: ignore[arg-type]
    ],
)
def test_bad_keys_raise_naming_channel_and_key(keys, what):
    with pytest.raises(ToonfaceError, match=what) as e:
        Curve("browDownLeft", keys)
    assert "browDownLeft" in str(e.value)


def test_from_samples_is_dense_linear_and_sample_reproduces():
    v = np.sin(np.linspace(0, 3, 40))
    c = Curve.from_samples("x", v)
    assert len(c) == 40 and all(k.interpolation == "linear" for k in c)
    frames, s = c.sample(fps=60, source_fps=30)
    assert frames.size == 79
    np.testing.assert_allclose(s[::2], v, atol=1e-12)


def test_slope_is_the_derivative_of_evaluate():
    c = rich_curve()
    t = np.concatenate([np.linspace(0.31, 30.71, 97), [3.0, 11.0, 19.0, 27.5]])  # no key times
    h = 1e-6
    numeric = (c.evaluate(t + h) - c.evaluate(t - h)) / (2 * h)
    np.testing.assert_allclose(c.slope(t), numeric, atol=1e-5)
    assert c.slope(-1.0) == 0.0 and c.slope(40.0) == 0.0 and c.slope(22.0) == 0.0


def _numpy_solve(x, t):
    """solve_bezier_u's numpy form before its compiled bisection step (one Bezier per time)."""
    from curves.model import bezier_derivative, bezier_point

    grid = np.linspace(0.0, 1.0, 33)
    xg = bezier_point(x[:, :, None], grid[None, :])
    j = np.argmax(xg >= t[:, None], axis=1)
    j = np.where((xg >= t[:, None]).any(axis=1), j, 32)
    lo, hi = grid[np.maximum(j - 1, 0)], grid[j]
    for _ in range(44):
        mid = 0.5 * (lo + hi)
        below = bezier_point(x, mid) < t
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    u = 0.5 * (lo + hi)
    for _ in range(2):
        dx = bezier_derivative(x, u)
        fx = bezier_point(x, u) - t
        step = np.where(np.abs(dx) > 1e-12, fx / np.where(np.abs(dx) > 1e-12, dx, 1.0), 0.0)
        u = np.clip(u - step, lo, hi)
    return u


def test_bezier_solve_equals_its_numpy_form_to_the_bit():
    from curves.model import solve_bezier_u

    rng = np.random.default_rng(53)
    for _ in range(60):
        k = int(rng.integers(1, 40))
        t0 = np.cumsum(rng.uniform(0.01, 30.0, k)) * 10 ** rng.uniform(-2, 2)
        d = rng.uniform(0.01, 30.0, k)
        # handles up to the whole interval each: x(u) folds back where they overlap
        a = rng.choice([0.0, 1 / 3, 1.0, 0.7], k) * d
        b = rng.choice([0.0, 1 / 3, 1.0, 0.9], k) * d
        x = np.stack([t0, t0 + a, t0 + d - b, t0 + d])
        rows = rng.integers(0, k, int(rng.integers(1, 500)))
        t = x[0, rows] + rng.random(rows.size) * (x[3, rows] - x[0, rows])
        t[: rows.size // 10] = x[0, rows[: rows.size // 10]]  # at the interval's start
        want = _numpy_solve(x[:, rows], t)
        np.testing.assert_array_equal(solve_bezier_u(x[:, rows], t), want)
        np.testing.assert_array_equal(solve_bezier_u(x, t, rows), want)
