"""The banded Viterbi recursion in numpy, array by array: the reference the compiled kernel
(stylize/matchers/_viterbi_kernel.py) must equal to the bit in float32.

``viterbi_multi(...)`` has the interface of :func:`stylize.matchers.hmm.viterbi_multi`; its
``bound`` drops whole chains (checked every 4th node), where the kernel drops single states,
so with a bound the two agree on every end state within it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree


def _first_min(c: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """``(c.min(axis=0), c.argmin(axis=0))`` for a few rows ``c[k]``, by a knockout of pairs.

    The right one of a pair wins only if strictly smaller, so the first of
    equal minima wins, as ``argmin``'s does; faster than ``argmin`` over the
    first axis, which copies the array to a transposed layout.
    """
    vals = [c[k] for k in range(c.shape[0])]
    idx: list[NDArray[np.intp] | int] = list(range(c.shape[0]))
    while len(vals) > 1:
        nv, ni = [], []
        for a in range(0, len(vals) - 1, 2):
            right = vals[a + 1] < vals[a]
            nv.append(np.minimum(vals[a], vals[a + 1]))
            ni.append(np.where(right, idx[a + 1], idx[a]))
        if len(vals) % 2:
            nv.append(vals[-1])
            ni.append(idx[-1])
        vals, idx = nv, ni
    first = idx[0]
    if isinstance(first, int):  # a single row
        first = np.full(vals[0].shape, first, dtype=np.intp)
    return np.array(vals[0], copy=True), first


def viterbi_multi(
    phi_ps: list[NDArray[np.float64]],
    ps: list[NDArray[np.float64]],
    motion_of: NDArray[np.int64],
    phi_q: list[NDArray[np.float64]],
    q: list[NDArray[np.float64]],
    lam: NDArray[np.float64],
    band: int,
    dtype: type = np.float64,
    breaks: list[NDArray[np.bool_] | None] | None = None,
    bound: NDArray[np.float64] | None = None,
):
    """:func:`viterbi_batch` for chains against several motion curves at once (lock step).

    Chain ``s`` runs against motion curve ``motion_of[s]`` (``phi_ps``, ``ps``
    and ``breaks`` are per motion curve).  The states of shorter motion
    curves are padded on the right with states of infinite cost that no jump
    reaches a real state from (jumps only go forward), so every chain's
    costs, first states and paths are those of :func:`viterbi_batch` on its
    own motion curve, to the bit; only numpy's per-call overhead is shared.
    Returned costs and starts have the length of the chain's motion curve.
    """
    ms = [x.size for x in ps]
    m = max(ms)
    S = len(q)
    K = len(ps)
    multi = K > 1
    breaks = [None] * K if breaks is None else breaks
    # Longest chains first: the chains still running at node i are a prefix.
    order = np.argsort([-len(x) for x in q], kind="stable")
    lens = np.array([len(q[s]) for s in order])
    mot = np.asarray(motion_of, dtype=np.int64)[order]
    nmax = int(lens[0])
    PQ = np.zeros((S, nmax, 3), dtype=dtype)
    DQ = np.zeros((S, nmax), dtype=dtype)
    for r, s in enumerate(order):
        PQ[r, : lens[r]] = phi_q[s]
        DQ[r, 1 : lens[r]] = lam[s] * np.abs(np.diff(q[s]))
    # motion features per motion curve, padded with inf states (emission inf there)
    PM = np.full((3, K, m), np.inf, dtype=dtype)
    for k_, fp in enumerate(phi_ps):
        PM[:, k_, : ms[k_]] = fp.T.astype(dtype)
    P0, P1, P2 = PM[0], PM[1], PM[2]

    def emission(i: int, rows: slice | NDArray[np.int64]) -> NDArray[np.float64]:
        # ||phi_q(i) - phi_p(j)|| for the running chains and every frame j
        if multi:  # the same arithmetic on gathered rows, in place
            mr = mot[rows]
            e = P0.take(mr, axis=0)
            e -= PQ[rows, i, 0, None]
            np.square(e, out=e)
            for P, c in ((P1, 1), (P2, 2)):
                f = P.take(mr, axis=0)
                f -= PQ[rows, i, c, None]
                np.square(f, out=f)
                e += f
        else:
            e = (P0 - PQ[rows, i, 0, None]) ** 2
            e += (P1 - PQ[rows, i, 1, None]) ** 2
            e += (P2 - PQ[rows, i, 2, None]) ** 2
        return np.sqrt(e)

    limit = None
    if bound is not None:
        # lower bound of what nodes i+1.. still add: each node's smallest emission, its
        # nearest motion feature (k-d tree on the very float values the costs use)
        emin = np.zeros((S, nmax))
        for k_ in range(K):
            mine = np.flatnonzero(mot == k_)
            if mine.size:
                tree = cKDTree(PM[:, k_, : ms[k_]].T.astype(float))
                emin[mine] = tree.query(PQ[mine].reshape(-1, 3).astype(float))[0].reshape(mine.size, nmax)
        emin[np.arange(nmax)[None, :] >= lens[:, None]] = 0.0
        rest = np.cumsum(emin[:, ::-1], axis=1)[:, ::-1]
        rest = np.concatenate([rest[:, 1:], np.zeros((S, 1))], axis=1)
        b = np.asarray(bound, dtype=float)[order][:, None]
        limit = b * (1.0 + 1e-4) + 1e-12 - rest * (1.0 - 1e-4)

    D = min(band, max(ms) - 1)
    # jump costs by target state, per motion curve: J[k, c, j] = |p(j) - p(j - d)| (d = D - k),
    # inf where j < d, where the jump crosses a break and on padded states
    JM = np.full((D, K, m), np.inf, dtype=dtype)
    for k_, (pk, bk) in enumerate(zip(ps, breaks, strict=True)):
        mk = pk.size
        jumps = [np.abs(pk[d:] - pk[:-d]).astype(dtype) for d in range(1, min(band, mk - 1) + 1)]
        if bk is not None and bk.any():
            cb = np.concatenate([[0], np.cumsum(bk)])
            for d in range(1, len(jumps) + 1):
                crossed = cb[d:] - cb[:-d] > 0
                jumps[d - 1] = np.where(crossed, np.inf, jumps[d - 1]).astype(dtype)
        for d in range(1, len(jumps) + 1):
            JM[D - d, k_, d:mk] = jumps[d - 1]
    # Costs live in rows padded with D inf columns on the left, so that the cost of the
    # source state j - d of every jump d is one strided view: V[k, a, j] = cost[a, j - (D - k)].
    cpad = np.full((S, D + m), np.inf, dtype=dtype)
    cpad[:, D:] = emission(0, slice(0, S))
    J = JM  # (D, K, m): with several motion curves the running chains' rows are gathered per step
    darg = (D - np.arange(D)).astype(np.int16)
    start = np.tile(np.arange(m, dtype=np.int32), (S, 1))
    backs: list[NDArray[np.int16]] = []
    back_rows: list[NDArray[np.int64] | None] = []  # rows of backs[i] when chains were dropped
    dead_cost = np.full(m, np.inf)
    cost_out: list[NDArray[np.float64]] = [dead_cost] * S
    start_out: list[NDArray[np.int64]] = [np.zeros(m, dtype=np.int64)] * S
    rows = np.arange(S)  # sorted-order rows still running, ascending (so longest first)
    pruned = False  # rows is then an index array, not a prefix

    def prune(i: int) -> None:
        nonlocal cpad, start, rows, pruned
        live = cpad[:, D:].min(axis=1) <= limit[rows, i]
        if not live.all():
            cpad, start, rows = cpad[live], start[live], rows[live]
            pruned = True

    if limit is not None:
        prune(0)
    cols = np.arange(m)
    item = cpad.itemsize
    for i in range(1, nmax):
        if rows.size == 0:
            break
        if lens[rows[-1]] <= i:  # chains that ended at node i - 1 (a suffix of rows)
            ended = lens[rows] <= i
            for c in np.flatnonzero(ended):
                cost_out[rows[c]], start_out[rows[c]] = cpad[c, D:], start[c]
            keep = ~ended
            cpad, start, rows = cpad[keep], start[keep], rows[keep]
            if rows.size == 0:
                break
        active = rows.size
        sel: slice | NDArray[np.int64] = rows if pruned else slice(0, active)
        dq = DQ[sel, i, None]
        V = np.ndarray((D, active, m), dtype=dtype, buffer=cpad, strides=(item, cpad.strides[0], item))
        if multi:
            cand = J.take(mot[sel], axis=1)
            cand -= dq[None]
        else:
            cand = np.subtract(J, dq[None])
        np.abs(cand, out=cand)
        cand += V
        # the first minimum is the longest jump: ties keep it, as the reference does
        best, first = _first_min(cand)
        arg = darg[first]
        arg[~(best < np.inf)] = 0
        nxt = np.empty((active, D + m), dtype=dtype)
        nxt[:, :D] = np.inf
        np.add(best, emission(i, sel), out=nxt[:, D:])
        cpad = nxt
        src = cols - arg
        src += (np.arange(active) * m)[:, None]
        start = np.take(start, src)
        backs.append(arg)
        back_rows.append(rows if pruned else None)
        if limit is not None and (i % 4 == 0 or i == nmax - 1):
            prune(i)
    for c, r in enumerate(rows):
        cost_out[r], start_out[r] = cpad[c, D:], start[c]

    inv = np.empty(S, dtype=np.int64)
    inv[order] = np.arange(S)

    def back(s: int, end: int) -> NDArray[np.int64]:
        r = int(inv[s])
        n = int(lens[r])
        states = np.empty(n, dtype=np.int64)
        states[-1] = end
        for i in range(n - 1, 0, -1):
            br = back_rows[i - 1]
            c = r if br is None else int(np.searchsorted(br, r))
            states[i - 1] = states[i] - int(backs[i - 1][c, states[i]])
        return states

    mo = np.asarray(motion_of, dtype=np.int64)
    cost = [cost_out[inv[s]][: ms[mo[s]]] for s in range(S)]
    return cost, [start_out[inv[s]][: ms[mo[s]]] for s in range(S)], back
