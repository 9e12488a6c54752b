"""Compiled loop of :func:`stylize.segmentation.segment_curve`: where the example curve is cut.

:func:`split_tree` runs the top-down recursive segmentation of the paper on the key times
and values alone and returns every segment's first and last key in the order
``segment_curve`` lists them (pre-order: a segment, then its left part's segments, then
its right part's).  A segment of at least ``2k - 1`` keys is split at the key of largest
deviation from the chord joining its ends (``split="salient"``, the first such key when
several deviate equally) or at its middle key (``"middle"``), so that both parts keep ``k``
keys.  The deviation is ``|v[i] - (v[lo] + (v[hi] - v[lo]) * (t[i] - t[lo]) / (t[hi] - t[lo]))|``,
the same IEEE operations as the Python form in ``tests/test_segmentation.py``
(``test_segment_curve_cuts_where_the_python_form_did``), so the same cuts.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def split_tree(
    t: NDArray[np.float64], v: NDArray[np.float64], k: int, middle: bool
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``(first, last)`` key index of every segment of a curve of ``t.size >= k`` keys, in pre-order."""
    n = t.size
    cap = 2 * n  # a binary tree over n - 1 intervals has fewer than 2n nodes
    first = np.empty(cap, dtype=np.int64)
    last = np.empty(cap, dtype=np.int64)
    stack_lo = np.empty(cap, dtype=np.int64)
    stack_hi = np.empty(cap, dtype=np.int64)
    stack_lo[0], stack_hi[0] = 0, n - 1
    depth, count = 1, 0
    while depth:
        depth -= 1
        lo, hi = stack_lo[depth], stack_hi[depth]
        first[count], last[count] = lo, hi
        count += 1
        if hi - lo + 1 < 2 * k - 1:
            continue
        a, b = lo + k - 1, hi - k + 1  # both children keep at least k keys
        if middle:
            mid = (lo + hi) // 2
            s = mid if a <= mid <= b else a
        else:
            tl, vl, rise, run = t[lo], v[lo], v[hi] - v[lo], t[hi] - t[lo]
            best, s = -1.0, a
            for i in range(a, b + 1):
                dev = abs(v[i] - (vl + rise * (t[i] - tl) / run))
                if dev > best:
                    best, s = dev, i
        stack_lo[depth], stack_hi[depth] = s, hi  # the right part is popped after the left
        stack_lo[depth + 1], stack_hi[depth + 1] = lo, s
        depth += 2
    return first[:count], last[:count]
