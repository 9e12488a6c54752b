"""The banded min-cost Viterbi recursion of one chain, compiled (numba).

This is the inner loop of :func:`stylize.matchers.hmm_chains.viterbi_multi` (paper,
"Third Approach"): for every node ``i`` of the example chain and every
motion state ``j``

    C(i, j) = min_{d = 1..D} [ C(i-1, j-d) + | |p(j) - p(j-d)| - lambda |q(i) - q(i-1)| | ]
              + ||phi_q(i) - phi_p(j)||

with ``C(0, j) = ||phi_q(0) - phi_p(j)||`` (every frame may begin a window,
I = [1, 0, ...]).  Equal costs go to the longest jump, as in the reference
``tests/naive/viterbi.py``.  The arithmetic is that of the numpy recursion
of ``tests/naive/viterbi_numpy.py``, operation for operation in the arrays'
own float type (float32 in the pipeline): the jump costs ``|p(j) - p(j-d)|``
and ``lambda |dq|`` come in precomputed and rounded to that type, the
emission adds the three squared feature differences in order, and the
minimum is exact; so the costs, first states and back pointers are those of
the numpy recursion to the bit
(tests/test_matchers_hmm.py::test_compiled_recursion_equals_the_numpy_form_to_the_bit).
:func:`nearest_distances` equals the brute-force nearest distance to 1e-14
relative (``test_nearest_distances_equal_brute_force``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True)
def viterbi_chain(
    phi_p: NDArray,  # (3, M) motion features, float32 or float64
    jumps: NDArray,  # (D, M): jumps[d - 1, j] = |p(j) - p(j - d)|, inf where j < d or over a break
    phi_q: NDArray,  # (n, 3) node features, same float type
    dq: NDArray,  # (n,): dq[i] = lambda |q(i) - q(i-1)| (dq[0] unused)
    limit: NDArray,  # (n,) float64: a state whose cost at node i exceeds limit[i] is dropped (inf)
    use_limit: bool,
    cost: NDArray,  # out (M,): the best cost ending at each state (inf if none, or if dropped)
    start: NDArray,  # out (M,) int64: the first state of that path
    back: NDArray,  # out (n - 1, M) int16 (int32 past 32767): back[i - 1, j] = jump d into j (0: none)
) -> bool:
    """Run one chain; return False if ``limit`` dropped all its states (``cost`` is then all inf)."""
    n = phi_q.shape[0]
    D, M = jumps.shape
    inf = cost.dtype.type(np.inf)
    prev = np.empty(M, dtype=cost.dtype)
    nxt = np.empty(M, dtype=cost.dtype)
    s_prev = np.empty(M, dtype=np.int64)
    s_next = np.empty(M, dtype=np.int64)
    low = inf
    for j in range(M):
        e0 = phi_p[0, j] - phi_q[0, 0]
        e = e0 * e0
        e1 = phi_p[1, j] - phi_q[0, 1]
        e = e + e1 * e1
        e2 = phi_p[2, j] - phi_q[0, 2]
        e = e + e2 * e2
        prev[j] = np.sqrt(e)
        if use_limit and not prev[j] <= limit[0]:
            prev[j] = inf  # no path through this state can end within the bound
        s_prev[j] = j
        if prev[j] < low:
            low = prev[j]
    if use_limit and not low < inf:
        cost[:] = inf
        start[:] = 0
        return False
    # states lo..hi bound the finite costs of the node before; only lo+1..hi+D can be reached
    lo, hi = M, -1
    for j in range(M):
        if prev[j] < inf:
            if j < lo:
                lo = j
            hi = j
    for i in range(1, n):
        d_q = dq[i]
        q0, q1, q2 = phi_q[i, 0], phi_q[i, 1], phi_q[i, 2]
        low = inf
        j0, j1 = lo + 1, min(M - 1, hi + D)
        nlo, nhi = M, -1
        for j in range(M):
            if j < j0 or j > j1:  # unreachable: what the full recursion gives it
                nxt[j] = inf
                back[i - 1, j] = 0
                s_next[j] = s_prev[j]
                continue
            best = inf
            arg = 0
            for d in range(D, 0, -1):  # longest jump first: it keeps ties
                if d > j:
                    continue
                c = abs(jumps[d - 1, j] - d_q) + prev[j - d]
                if c < best:
                    best = c
                    arg = d
            back[i - 1, j] = arg
            s_next[j] = s_prev[j - arg]
            if not best < inf:  # no path reaches this state (inf + emission is inf)
                nxt[j] = inf
                continue
            e0 = phi_p[0, j] - q0
            e = e0 * e0
            e1 = phi_p[1, j] - q1
            e = e + e1 * e1
            e2 = phi_p[2, j] - q2
            e = e + e2 * e2
            nxt[j] = best + np.sqrt(e)
            if use_limit and not nxt[j] <= limit[i]:
                nxt[j] = inf
                continue
            if nxt[j] < low:
                low = nxt[j]
            if j < nlo:
                nlo = j
            nhi = j
        prev, nxt = nxt, prev
        s_prev, s_next = s_next, s_prev
        if not low < inf:
            if use_limit:
                cost[:] = inf
                start[:] = 0
                return False
            nlo, nhi = 0, -1  # nothing finite: every later state is unreachable
        lo, hi = nlo, nhi
    cost[:] = prev
    start[:] = s_prev
    return True


@numba.njit(cache=True, nogil=True)
def viterbi_chains(
    phi_ps: NDArray,  # (K, 3, m) motion features per motion curve (padded past ms[k])
    jumps: NDArray,  # (K, D, m) jump costs per motion curve (as in viterbi_chain)
    ms: NDArray,  # (K,) int64 states per motion curve
    motion_of: NDArray,  # (S,) int64 motion curve of each chain
    phi_q: NDArray,  # (T, 3) node features of all chains, chain s at rows qoff[s]:qoff[s + 1]
    dq: NDArray,  # (T,) lambda |dq| of all chains, the same rows
    qoff: NDArray,  # (S + 1,) int64
    limit: NDArray,  # (T,) float64, the same rows (ignored unless use_limit)
    use_limit: bool,
    cost: NDArray,  # out (S, m)
    start: NDArray,  # out (S, m) int64
    back: NDArray,  # out flat int16 (int32 past 32767), room for every chain's (n - 1) x M pointers
    back_at: NDArray,  # out (S,) int64: where chain s's pointers start in ``back`` (-1: dropped)
) -> None:
    """:func:`viterbi_chain` for every chain of a pass; dropped chains take no room in ``back``."""
    at = 0
    for s in range(motion_of.size):
        k = motion_of[s]
        M = ms[k]
        a, b = qoff[s], qoff[s + 1]
        n = b - a
        bk = back[at : at + (n - 1) * M].reshape((n - 1, M))
        alive = viterbi_chain(
            phi_ps[k, :, :M],
            jumps[k, :, :M],
            phi_q[a:b],
            dq[a:b],
            limit[a:b] if use_limit else limit,
            use_limit,
            cost[s, :M],
            start[s, :M],
            bk,
        )
        if alive:
            back_at[s] = at
            at += (n - 1) * M
        else:
            back_at[s] = -1


@numba.njit(cache=True, nogil=True)
def nearest_distances(points: NDArray, queries: NDArray) -> NDArray:
    """Euclidean distance (float64) from each of ``queries`` (T, 3) to its nearest of ``points`` (M, 3).

    A sweep along the first coordinate: the points sorted by it, each query
    looks outward from where it would sort and stops once the first
    coordinate alone is as far as the nearest point found.  Exact (what a
    k-d tree returns, up to the last bit of the sum of squares); the HMM's
    bound reads it as each node's smallest emission.
    """
    order = np.argsort(points[:, 0])
    P = np.empty((points.shape[0], 3))
    for r in range(order.size):
        for c in range(3):
            P[r, c] = points[order[r], c]
    x = P[:, 0].copy()
    M = x.size
    out = np.empty(queries.shape[0])
    for t in range(queries.shape[0]):
        q0, q1, q2 = float(queries[t, 0]), float(queries[t, 1]), float(queries[t, 2])
        hi = np.searchsorted(x, q0)
        lo = hi - 1
        best = np.inf
        while lo >= 0 or hi < M:
            if hi < M:
                d0 = x[hi] - q0
                if d0 * d0 >= best:
                    hi = M
                else:
                    d1, d2 = P[hi, 1] - q1, P[hi, 2] - q2
                    dd = d0 * d0 + d1 * d1 + d2 * d2
                    if dd < best:
                        best = dd
                    hi += 1
            if lo >= 0:
                d0 = q0 - x[lo]
                if d0 * d0 >= best:
                    lo = -1
                else:
                    d1, d2 = P[lo, 1] - q1, P[lo, 2] - q2
                    dd = d0 * d0 + d1 * d1 + d2 * d2
                    if dd < best:
                        best = dd
                    lo -= 1
        out[t] = np.sqrt(best)
    return out
