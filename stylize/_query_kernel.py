"""Compiled loop of :func:`stylize.queries.make_queries`: query samples read from a curve table.

:func:`read_table` is ``np.interp(times, grid, table)`` for the sample times of many
queries at once, each query's times increasing.  It finds each time's table interval by
walking forward from the previous sample's (bisecting for a query's first sample) and
then takes numpy's own arithmetic of ``np.interp``: ``slope * (t - x[j]) + y[j]`` with
``slope = (y[j+1] - y[j]) / (x[j+1] - x[j])``, the end values outside the table, ``y[j]``
where ``t`` is a grid point, and numpy's fallbacks where that gives NaN.  So the samples
are those of ``np.interp`` to the bit, without its call per parent curve and the
gathers around it.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def read_table(
    out: NDArray[np.float64],
    times: NDArray[np.float64],
    first: NDArray[np.int64],
    sizes: NDArray[np.int64],
    grid: NDArray[np.float64],
    table: NDArray[np.float64],
) -> None:
    """``out[a:a+k] = np.interp(times[a:a+k], grid, table)`` for every ``a, k`` of ``first, sizes``.

    ``grid`` is strictly increasing and ``times`` finite; within each run ``times`` should
    not decrease (else the bisection restarts, which is only slower).
    """
    n = grid.size
    left, right = table[0], table[n - 1]
    for q in range(first.size):
        j = -1  # grid[j] <= t < grid[j + 1]; -1 before the grid, n - 1 at or past its end
        for i in range(first[q], first[q] + sizes[q]):
            t = times[i]
            if j < 0 or t < grid[j]:
                lo, hi = 0, n  # bisect: the last grid point <= t
                while lo < hi:
                    mid = (lo + hi) // 2
                    if grid[mid] <= t:
                        lo = mid + 1
                    else:
                        hi = mid
                j = lo - 1
            else:
                while j + 1 < n and grid[j + 1] <= t:
                    j += 1
            if j < 0:
                out[i] = left
            elif j == n - 1:
                out[i] = right if t > grid[j] else table[j]
            elif grid[j] == t:
                out[i] = table[j]
            else:
                slope = (table[j + 1] - table[j]) / (grid[j + 1] - grid[j])
                v = slope * (t - grid[j]) + table[j]
                if np.isnan(v):
                    v = slope * (t - grid[j + 1]) + table[j + 1]
                    if np.isnan(v) and table[j] == table[j + 1]:
                        v = table[j]
                out[i] = v
