"""evaluate_curves gives Curve.evaluate's values to the bit, many curves at once."""

import numpy as np

from curves.evaluate import evaluate_curves
from curves.model import Curve, Key
from stylize.synthetic import keyed_take


def test_same_values_as_evaluate_to_the_bit():
    take = keyed_take("anger", seed=3, seconds=4.0)
    rng = np.random.default_rng(0)
    curves = list(take.curves.values())[:12]
    # a constant, a linear and a one-key curve among the artist-style Bezier ones
    curves.append(Curve("c", [Key(0.0, 0.0, "constant"), Key(5.0, 1.0, "linear"), Key(9.0, -1.0)]))
    curves.append(Curve("one", [Key(2.0, 0.5)]))
    times = [np.sort(rng.uniform(c.start - 3, c.end + 3, 200)) for c in curves]
    times[0] = np.concatenate([times[0], [c.time for c in curves[0].keys]])  # exactly at keys
    times[1] = np.empty(0)
    got = evaluate_curves(curves, times)
    for c, t, g in zip(curves, times, got, strict=True):
        want = c.evaluate(t) if t.size else np.empty(0)
        assert g.shape == want.shape
        assert np.array_equal(g.view(np.int64), want.view(np.int64)), c.name
