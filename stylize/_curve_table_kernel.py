"""Compiled loops of :func:`stylize.segmentation.curve_table`: the points of a curve's table.

``curve_table`` samples each Bezier interval uniformly in its parameter u and evaluates the
cubic Bezier of the model (:func:`curves.model.bezier_point`) in time and in value.  Done
with numpy that is some fifty passes over the table; here it is two loops, with the same IEEE
operations in the same order, so the same points to the bit:

- :func:`table_parameters`: the interval and parameter u of every point;
- :func:`table_points`: the Bezier controls with Blender's handle shortening, the two cubics,
  the ends of linear and constant intervals, and the fold filter (first crossing of every
  time).  The cubes ``(1 - u)**3`` and ``u**3`` are not computed here but passed in, computed
  by numpy as ``bezier_point`` computes them: numpy's ``power`` is its own SIMD code, whose
  last bits differ from the C library's ``pow`` that compiled code would call.  The squares
  are products, as numpy's ``**2`` is.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def table_parameters(
    kt: NDArray[np.float64], interp: NDArray[np.int64], per_frame: float
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """``(seg, u)`` of every table point: ``count`` points per interval, ``u = j / count``.

    ``count`` is ``max(1, ceil(d * per_frame))`` for a Bezier interval of ``d`` frames
    (interpolation code 2), 2 for a constant one (0, a step) and 1 for a linear one (1).
    """
    n = kt.size
    count = np.empty(n - 1, dtype=np.int64)
    total = 0
    for i in range(n - 1):
        if interp[i] == 2:
            c = int(np.ceil((kt[i + 1] - kt[i]) * per_frame))
            count[i] = c if c > 1 else 1
        else:
            count[i] = 2 if interp[i] == 0 else 1
        total += count[i]
    seg = np.empty(total, dtype=np.int64)
    u = np.empty(total)
    k = 0
    for i in range(n - 1):
        c = count[i]
        for j in range(c):
            seg[k] = i
            u[k] = j / c
            k += 1
    return seg, u


@numba.njit(cache=True)
def table_points(
    kt: NDArray[np.float64],
    kv: NDArray[np.float64],
    interp: NDArray[np.int64],
    w_out: NDArray[np.float64],
    w_in: NDArray[np.float64],
    s_out: NDArray[np.float64],
    s_in: NDArray[np.float64],
    seg: NDArray[np.int64],
    u: NDArray[np.float64],
    mu3: NDArray[np.float64],
    u3: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The table ``(x, y)``: every point's Bezier (or linear/constant) value, then the last key,
    then only the points whose x exceeds every x before (strictly increasing x).

    ``mu3`` and ``u3`` are numpy's ``(1.0 - u) ** 3`` and ``u ** 3`` (module docstring).
    """
    m = seg.size
    x = np.empty(m + 1)
    y = np.empty(m + 1)
    for i in range(m):
        s = seg[i]
        t0, t1, v0, v1 = kt[s], kt[s + 1], kv[s], kv[s + 1]
        if interp[s] == 2:
            dd = t1 - t0
            a = min(w_out[s], 1.0) * dd
            b = min(w_in[s + 1], 1.0) * dd
            ui = u[i]
            mu = 1.0 - ui
            # bezier_point: mu**3 c0 + 3 mu**2 u c1 + 3 mu u**2 c2 + u**3 c3, left to right
            c1 = 3 * (mu * mu) * ui
            c2 = 3 * mu * (ui * ui)
            x[i] = mu3[i] * t0 + c1 * (t0 + a) + c2 * (t1 - b) + u3[i] * t1
            y[i] = mu3[i] * v0 + c1 * (v0 + s_out[s] * a) + c2 * (v1 - s_in[s + 1] * b) + u3[i] * v1
        else:
            x[i] = np.nextafter(t1, t0) if u[i] > 0 else t0
            y[i] = v0
    x[m] = kt[kt.size - 1]
    y[m] = kv[kv.size - 1]
    keep = np.empty(m + 1, dtype=np.bool_)
    keep[0] = True
    top = x[0]
    for i in range(1, m + 1):
        keep[i] = x[i] > top
        if x[i] > top:
            top = x[i]
    return x[keep], y[keep]
