"""numpy's pairwise summation, compiled: what ``np.add.reduce`` of a contiguous float64 row adds.

The compiled matcher kernels reproduce numpy's sums to the bit, so that their results equal
the numpy forms kept beside them as references; numpy reduces a contiguous row by pairwise
summation, which this module mirrors for rows up to ``PAIRWISE_MAX`` terms
(``tests/test_pairwise.py`` checks it against ``np.add.reduce``).

numba's cache does not see changes in a function another file's kernel
calls: after editing this file, delete the ``__pycache__`` of
``stylize/matchers`` so that the distance and SAX kernels compile afresh.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

PAIRWISE_MAX = 8192  # numpy may sum longer rows in buffer-sized pieces: not mirrored here


# One explicit signature: numba crashes loading a cached recursive function compiled for
# several argument types (a literal 0 and an int64 ``lo`` make two).
@numba.njit("float64(float64[::1], int64, int64)", cache=True, error_model="numpy")
def pairwise_sum(a: NDArray[np.float64], lo: int, n: int) -> float:
    """``np.add.reduce(a[lo:lo+n])`` by numpy's pairwise summation, in its order of additions.

    Below 8 terms one by one from zero; up to 128, 8 partial sums over blocks of 8, combined
    as ``((r0+r1)+(r2+r3))+((r4+r5)+(r6+r7))``, then the rest one by one; above, the sums of
    two halves (the first a multiple of 8 terms).  Exact for ``n <= PAIRWISE_MAX``.
    """
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    if n <= 128:
        r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
        r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
        i = 8
        stop = n - n % 8
        while i < stop:
            j = lo + i
            r0 += a[j]
            r1 += a[j + 1]
            r2 += a[j + 2]
            r3 += a[j + 3]
            r4 += a[j + 4]
            r5 += a[j + 5]
            r6 += a[j + 6]
            r7 += a[j + 7]
            i += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            res += a[lo + i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return pairwise_sum(a, lo, n2) + pairwise_sum(a, lo + n2, n - n2)


@numba.njit(cache=True)
def pairwise_sums(
    flat: NDArray[np.float64], first: NDArray[np.int64], m: NDArray[np.int64]
) -> NDArray[np.float64]:
    """``flat[first[i]:first[i]+m[i]].sum()`` for every i, numpy's order (``m[i] <= PAIRWISE_MAX``)."""
    out = np.empty(first.size)
    for i in range(first.size):
        out[i] = pairwise_sum(flat, first[i], m[i])
    return out
