"""Compiled loop of :func:`stylize.bridging.bridge_gap`: where a bridge needs breakdown keys.

:func:`breakdown_frames` runs the bridge's recursive refinement: the span ``a..b`` of the
smoothed mocap is bridged by the cubic Hermite interval with the performer's values and
slopes at its ends (:func:`stylize.bridging.hermite`), and wherever the smoothed mocap
strays more than ``tol`` from it, a key goes at the frame of largest deviation (the first
of equal ones) and both halves are refined in turn, down to halves of fewer than 4
frames.  The Hermite values are the same expressions as ``hermite``'s, left to right, so
the same frames as the numpy loop of ``tests/test_warping.py``
(``test_bridge_breakdowns_are_where_the_numpy_loop_put_them``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def breakdown_frames(
    smooth: NDArray[np.float64], slope: NDArray[np.float64], a: int, b: int, tol: float
) -> NDArray[np.int64]:
    """The frames strictly between ``a`` and ``b`` that get a breakdown key, increasing."""
    keep = np.zeros(b - a + 1, dtype=np.bool_)
    stack = [(a, b)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo < 4:
            continue
        length = float(hi - lo)
        d0, s0, d1, s1 = smooth[lo], slope[lo], smooth[hi], slope[hi]
        best, at = -1.0, -1
        for f in range(lo + 1, hi):
            u = (float(f) - lo) / (hi - lo)
            u2, u3 = u * u, u * u * u
            h = (
                (2 * u3 - 3 * u2 + 1) * d0
                + (u3 - 2 * u2 + u) * length * s0
                + (-2 * u3 + 3 * u2) * d1
                + (u3 - u2) * length * s1
            )
            dev = abs(h - smooth[f])
            if np.isnan(dev):  # np.argmax stops at the first NaN, which is never above tol
                best, at = dev, f
                break
            if dev > best:  # np.argmax: the first of equal deviations
                best, at = dev, f
        if best > tol:
            keep[at - a] = True
            stack.append((lo, at))
            stack.append((at, hi))
    return a + np.flatnonzero(keep)
