"""``Curve.evaluate`` of many curves at once, the same values to the bit.

:meth:`curves.model.Curve.evaluate` inverts x(u) of every Bezier interval by
a bracketing grid, 44 bisections and two Newton steps, each a handful of
numpy calls; on one channel's few hundred frames those calls, not their
arithmetic, are the cost.  :func:`evaluate_curves` does the per-curve
bookkeeping exactly as ``evaluate`` does, then solves the Bezier frames of
all curves in one call of the :func:`~curves.bezier.solve_bezier_u` and
:func:`~curves.bezier.bezier_point` that ``evaluate`` uses: every step there is
elementwise (one row per frame, the controls of each Bezier interval once), so
each frame gets the same arithmetic on the same values as in its own curve's
``evaluate``.

Guarantees
    The same values as ``Curve.evaluate`` to the bit, for constant, linear,
    one-key and Bezier curves, at and between keys
    (``tests/test_curves_evaluate.py``, ``test_same_values_as_evaluate_to_the_bit``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from common.errors import ToonfaceError
from curves.bezier import bezier_point, solve_bezier_u
from curves.model import INTERPOLATIONS, Curve


def evaluate_curves(
    curves: Sequence[Curve], times: Sequence[NDArray[np.float64]]
) -> list[NDArray[np.float64]]:
    """``[c.evaluate(t) for c, t in zip(curves, times)]`` for 1-d ``t``, with one Bezier solve for all.

    Raises
    ------
    ToonfaceError
        A curve without keys (as ``evaluate``).
    """
    outs: list[NDArray[np.float64]] = []
    xs, ys, ts, rs, where = [], [], [], [], []
    n_intervals = 0
    for ci, (curve, t) in enumerate(zip(curves, times, strict=True)):
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        n = len(curve.keys)
        if n == 0:
            raise ToonfaceError(f"channel {curve.name!r} has no keys to evaluate")
        kt, kv = curve.times, curve.values
        if n == 1:
            out = np.empty_like(tt)
            out[:] = kv[0]
            outs.append(out)
            continue
        seg = np.clip(np.searchsorted(kt, tt, side="right") - 1, 0, n - 2)
        before = tt <= kt[0]
        after = tt >= kt[-1]
        t0, t1, v0, v1 = kt[seg], kt[seg + 1], kv[seg], kv[seg + 1]
        interp = np.array([INTERPOLATIONS.index(k.interpolation) for k in curve.keys])[seg]
        u_lin = (tt - t0) / (t1 - t0)
        out = np.where(interp == 0, v0, v0 + (v1 - v0) * u_lin)
        bez = (interp == 2) & ~before & ~after
        out[before] = kv[0]  # Bezier frames are never before or after: same order as evaluate
        out[after] = kv[-1]
        if np.any(bez):
            intervals, rows = np.unique(seg[bez], return_inverse=True)  # controls once per interval
            x, y = curve._bezier_controls(intervals)
            rs.append(rows + n_intervals)
            n_intervals += intervals.size
            xs.append(x)
            ys.append(y)
            ts.append(tt[bez])
            where.append((ci, bez))
        outs.append(out)
    if xs:
        x, y, tt = np.concatenate(xs, axis=1), np.concatenate(ys, axis=1), np.concatenate(ts)
        rows = np.concatenate(rs)
        vals = bezier_point(y[:, rows], solve_bezier_u(x, tt, rows))
        o = 0
        for (ci, bez), tb in zip(where, ts, strict=True):
            outs[ci][bez] = vals[o : o + tb.size]
            o += tb.size
    return outs
