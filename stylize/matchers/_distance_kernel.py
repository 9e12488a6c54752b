"""Compiled kernel of the distance matcher: the paper's d(p(r), q_s) for a batch of queries.

:func:`distance_matrix` computes in one loop over queries and starts what the numpy form of
:func:`stylize.matchers.distance.profiles` (tests/naive/sse.py, ``numpy_profiles``: one
window-matrix product per query length, then the SSE by cumulative sums on a padded
(queries x starts) array, one call per step) computes.  It does the same IEEE operations on
the same values in the same order, so the distances are those of the numpy form to the bit
(tests/test_matchers_distance.py::test_kernel_profiles_equal_the_numpy_form_to_the_bit):

- a dot product ``q . p[r:r+m]`` is summed term by term from the first, as numpy's matmul
  does for the strided window matrix (not BLAS-able, so numpy's own inner loop; the caller
  keeps numpy for the only BLAS case, a single window, and for the FFT correlations);
- window sums are differences of running sums from zero (``np.cumsum``'s order);
- the SSE with the offset removed and the distance ``sqrt(SSE / n(s)) / range`` are the numpy
  form's expressions, evaluated left to right.

``q.sum()`` of each query is :func:`stylize._pairwise.pairwise_sums` (numpy's pairwise summation).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from stylize._pairwise import PAIRWISE_MAX, pairwise_sums

__all__ = ["OFFSET_CODES", "PAIRWISE_MAX", "distance_matrix", "pairwise_sums"]

OFFSET_CODES = {"none": 0, "mean": 1, "start": 2}


@numba.njit(cache=True)
def _window_dots(q: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
    """``q . w[r:r+m]`` for every start r, each summed term by term from the first.

    All starts at once, term j for every start in turn (SIMD across starts only, so each
    start's terms are added in order).
    """
    m = q.size
    acc = np.zeros(w.size - m + 1)
    for j in range(m):
        qj = q[j]
        for r in range(acc.size):
            acc[r] += qj * w[r + j]
    return acc


@numba.njit(cache=True)
def distance_matrix(
    p: NDArray[np.float64],
    flat: NDArray[np.float64],
    first: NDArray[np.int64],
    m: NDArray[np.int64],
    qsum: NDArray[np.float64],
    qsq: NDArray[np.float64],
    given: NDArray[np.bool_],
    dots: NDArray[np.float64],
    offset: int,
    scale: float,
    run_lo: NDArray[np.int64],
    run_hi: NDArray[np.int64],
) -> NDArray[np.float64]:
    """(queries x starts) distances ``sqrt(SSE(r) / m) / scale``, padded past each last start.

    Query ``i`` is ``flat[first[i]:first[i]+m[i]]`` with sum ``qsum[i]`` and squared norm
    ``qsq[i]``; its dot products with the windows of ``p`` are read from ``dots[i]`` where
    ``given[i]``, else summed here.  ``offset`` is an :data:`OFFSET_CODES` value (module
    docstring of :mod:`stylize.matchers.distance`).  Only windows within one of the runs
    ``run_lo[k]..run_hi[k]`` (samples, inclusive) are computed; the other starts up to the
    last get ``inf``, entries past it are left unset.
    """
    n = p.size
    csum = np.empty(n + 1)
    csum2 = np.empty(n + 1)
    csum[0] = 0.0
    csum2[0] = 0.0
    for i in range(n):
        csum[i + 1] = csum[i] + p[i]
        csum2[i + 1] = csum2[i] + p[i] * p[i]
    out = np.empty((first.size, n))
    for i in range(first.size):
        mi = m[i]
        f = first[i]
        mm = float(mi)
        qs, qq = qsum[i], qsq[i]
        qm = qs / mm
        q0 = flat[f]
        asum = qs - mm * q0
        asq = qq - 2 * q0 * qs + mm * q0 * q0
        out[i, : n - mi + 1] = np.inf
        for k in range(run_lo.size):
            r0, r1 = run_lo[k], run_hi[k] - mi + 2  # starts r0..r1-1 keep the window in the run
            if r1 <= r0:
                continue
            acc = dots[i, r0:r1] if given[i] else _window_dots(flat[f : f + mi], p[r0 : r1 + mi - 1])
            for r in range(r0, r1):
                dot = acc[r - r0]
                s1 = csum[r + mi] - csum[r]
                s2 = csum2[r + mi] - csum2[r]
                if offset == 0:
                    sse = qq + s2 - 2 * dot
                elif offset == 1:
                    sse = (qq - qs * qm) + (s2 - s1 * s1 / mm) - 2 * (dot - qm * s1)
                else:
                    pr = p[r]
                    sse = asq + s2 - 2 * pr * s1 + mm * pr * pr - 2 * (dot - q0 * s1 - pr * asum)
                if sse < 0.0:  # np.maximum(sse, 0.0): keeps -0.0 and NaN as numpy does
                    sse = 0.0
                out[i, r] = np.sqrt(sse / mm) / scale
    return out
