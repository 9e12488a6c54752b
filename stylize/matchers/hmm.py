"""Third approach: HMM solved by the Viterbi algorithm (paper, "Third Approach").

The example segment Q forms the chain: its nodes are ``n`` points of the
segment, one every ``hmm_step`` motion frames; the states are the frames of
the motion curve P.  With features

    phi(x) = [x, h x', h^2 x'']           (paper's phi; h = ``feature_frames``
                                           puts the derivatives on the value's scale)

the emission cost is ``E(i, j) = ||phi(q(i)) - phi(p(j))||`` and the
transition cost from state j at node i to state k at node i+1 is

    T(i, j, k) = | |p(j) - p(k)| - lambda |q(i) - q(i+1)| |   for k > j, infinite otherwise

with lambda the ratio of the motion and example curves' lengths (the
paper's formula, per frame so that curves of different durations compare;
``lam`` overrides it).  The most probable (least-cost) state sequence is a
smooth, monotonic correspondence of example points to motion frames.

Subsequence matching
    ``I = [1, 0, ..., 0]`` pins the first node to the first state of the
    window searched; every motion frame may begin a window, so the first
    node's cost is its emission at every frame and the end state is free:
    one Viterbi pass gives the best path ending at every frame, and
    :mod:`stylize.coverage` picks among them.

The band
    Jumps ``k - j`` are limited to ``1..band`` (the example may run at up to
    ``band / hmm_step`` times and down to ``1 / hmm_step`` of its own speed),
    so a pass costs O(n * M * band) rather than O(n * M^2); it is exact when
    ``band >= M - 1``.  Equal costs go to the longest jump (the earliest
    previous state), as in the reference ``tests/naive/viterbi.py``.

Threshold scale: path cost per node divided by the channel's range.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from stylize.errors import ToonfaceError
from stylize.matchers import MotionCurve, Profile, Query


def node_indices(span: int, step: int) -> NDArray[np.int64]:
    """Sample indices (0..span) of the chain nodes, about one every ``step`` frames, both ends in."""
    return _node_indices(int(span), int(step)).copy()


@functools.lru_cache(maxsize=4096)
def _node_indices(span: int, step: int) -> NDArray[np.int64]:
    n = max(2, int(np.ceil(span / step)) + 1)
    return np.round(np.linspace(0, span, n)).astype(np.int64)


def features(
    x: NDArray[np.float64], dx: NDArray[np.float64], ddx: NDArray[np.float64], h: float
) -> NDArray[np.float64]:
    """phi = [x, h x', h^2 x''] stacked on the last axis."""
    return np.stack([x, h * dx, h * h * ddx], axis=-1)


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


def viterbi_batch(
    phi_p: NDArray[np.float64],
    p: NDArray[np.float64],
    phi_q: list[NDArray[np.float64]],
    q: list[NDArray[np.float64]],
    lam: NDArray[np.float64],
    band: int,
    dtype: type = np.float64,
    breaks: NDArray[np.bool_] | None = None,
    bound: NDArray[np.float64] | None = None,
):
    """Min-cost Viterbi for several chains against one motion curve, band-limited.

    Parameters
    ----------
    phi_p : (M, 3) motion features; p : (M,) motion values for the transition cost.
    phi_q, q : per chain, (n_s, 3) node features and (n_s,) node values.
    lam : (S,) lambda per chain.
    band : largest jump k - j.
    breaks : (M - 1,) bool, optional; ``breaks[j]`` forbids every jump over
        the edge from state j to j + 1 (used for the compacted uncovered runs).
    dtype : float type of the cost arrays; :func:`profiles` uses float32 (a
        fifth faster, same matches on the real take; the cost per node is
        then good to ~1e-6 relative), the exactness tests float64.
    bound : (S,) optional; the largest path cost of interest per chain.  A
        chain is dropped as soon as no path can end within it: every state's
        cost so far plus the smallest emission of each node still to come
        (transitions cost >= 0) exceeds ``bound`` (with a 1e-4 relative
        margin for rounding).  Its costs are then all ``inf``; the costs,
        starts and paths of every chain still running are those without a
        bound, exactly.

    Returns
    -------
    cost : list of (M,) arrays, the best path cost ending at each frame (inf if none).
    start : list of (M,) int arrays, the first state of that path.
    back : callable ``back(s, end) -> states`` for chain ``s``.
    """
    return viterbi_multi(
        [phi_p],
        [p],
        np.zeros(len(q), dtype=np.int64),
        phi_q,
        q,
        lam,
        band,
        dtype,
        [breaks],
        None if bound is None else np.asarray(bound, dtype=float),
    )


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


def profiles(
    motion: MotionCurve,
    queries: Sequence[Query],
    *,
    band: int = 4,
    hmm_step: int = 2,
    feature_frames: float = 6.0,
    lam: float | None = None,
    free: NDArray[np.bool_] | None = None,
    threshold: float | None = None,
    **_: object,
) -> list[Profile]:
    """Viterbi profiles: for every query and end frame, the best path's cost per node / range.

    Only the scale-1 query of each segment is needed (the path does the
    scaling); others are matched too if given.  ``free`` (optional, one
    bool per edge between frames) says which edges are still uncovered:
    the chain is then solved on the uncovered runs only, so every path it
    returns can still be accepted, at a fraction of the cost.  With
    ``threshold`` (the coverage's), a chain no path of which can come within
    it is dropped early (``bound`` of :func:`viterbi_batch`): its distances
    are then ``inf`` instead of values above the threshold, which the
    coverage could not accept anyway.
    """
    prep = _prepare(motion, queries, band, hmm_step, feature_frames, lam, free, threshold)
    if prep is None:
        return []
    out = viterbi_batch(*prep.viterbi_args(), band, np.float32, prep.breaks, prep.bound)
    return prep.finish(*out)


def profiles_many(requests: Sequence[tuple[MotionCurve, Sequence[Query], dict]]) -> list[list[Profile]]:
    """:func:`profiles` of several ``(motion, queries, keywords)`` requests in one Viterbi pass.

    The requests (one per channel, in the pipeline's lock step) must share
    ``band``; every chain runs against its own motion curve
    (:func:`viterbi_multi`), so each result equals ``profiles(motion,
    queries, **keywords)`` to the bit.
    """
    preps = []
    bands = set()
    for motion, queries, kw in requests:
        o = {k: kw[k] for k in ("band", "hmm_step", "feature_frames", "lam", "free", "threshold") if k in kw}
        bands.add(o.get("band", 4))
        preps.append(_prepare(motion, queries, **o))
    if len(bands) > 1:
        raise ToonfaceError(f"HMM: requests in one pass must share band, got {sorted(bands)}")
    live = [p for p in preps if p is not None]
    if not live:
        return [[] for _ in preps]
    band = bands.pop()
    phi_ps, ps, motion_of, phi_q, qv, lams, breaks, bounds = [], [], [], [], [], [], [], []
    for k, pr in enumerate(live):
        a, b_, c, d, e = pr.viterbi_args()
        phi_ps.append(a)
        ps.append(b_)
        phi_q += c
        qv += d
        lams.append(e)
        motion_of += [k] * len(c)
        breaks.append(pr.breaks)
        bounds.append(pr.bound)
    use_bound = all(x is not None for x in bounds)
    if not use_bound and any(x is not None for x in bounds):
        raise ToonfaceError("HMM: requests in one pass must all have a threshold or none")
    cost, start, back = viterbi_multi(
        phi_ps,
        ps,
        np.array(motion_of, dtype=np.int64),
        phi_q,
        qv,
        np.concatenate(lams),
        band,
        np.float32,
        breaks,
        np.concatenate(bounds) if use_bound else None,
    )
    out, o = [], 0
    for pr in preps:
        if pr is None:
            out.append([])
            continue
        n = len(pr.queries)
        sl = slice(o, o + n)
        out.append(pr.finish(cost[sl], start[sl], functools.partial(_shifted, back, o)))
        o += n
    return out


def _shifted(back, offset: int, s: int, end: int):
    return back(offset + s, end)


@dataclass
class _Prepared:
    """What :func:`profiles` sets up for one motion curve before its Viterbi pass."""

    motion: MotionCurve
    queries: Sequence[Query]
    phi_p: NDArray[np.float64]
    states: NDArray[np.int64]
    phi_q: list[NDArray[np.float64]]
    qv: list[NDArray[np.float64]]
    lams: NDArray[np.float64]
    nodes: list[NDArray[np.int64]]
    breaks: NDArray[np.bool_] | None
    bound: NDArray[np.float64] | None

    def viterbi_args(self):
        st = self.states
        return self.phi_p[st], self.motion.smooth[st], self.phi_q, self.qv, self.lams

    def finish(self, cost, start, back) -> list[Profile]:
        motion, queries, states, nodes = self.motion, self.queries, self.states, self.nodes
        ends = np.arange(motion.n)
        nn = np.array([len(ix) for ix in nodes])
        dist = np.full((len(queries), motion.n), np.inf)
        dist[:, states] = np.stack(cost).astype(np.float64) / nn[:, None] / motion.range
        first = np.zeros((len(queries), motion.n), dtype=np.int64)
        first[:, states] = states[np.stack(start)]
        pos = np.full(motion.n, -1, dtype=np.int64)
        pos[states] = np.arange(states.size)

        def path(end: int, s: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            qq = queries[s]
            tau = qq.segment.sample_times(qq.span)[nodes[s]]
            return tau, states[back(s, int(pos[end]))].astype(float)

        return [
            Profile(qq, first[s], ends, dist[s], None, functools.partial(path, s=s))
            for s, qq in enumerate(queries)
        ]


def _prepare(
    motion: MotionCurve,
    queries: Sequence[Query],
    band: int = 4,
    hmm_step: int = 2,
    feature_frames: float = 6.0,
    lam: float | None = None,
    free: NDArray[np.bool_] | None = None,
    threshold: float | None = None,
) -> _Prepared | None:
    """Chains, states, breaks and bound of :func:`profiles` (None if there is nothing to solve)."""
    if band < 1 or hmm_step < 1:
        raise ToonfaceError(f"HMM: band ({band}) and hmm_step ({hmm_step}) must be at least 1")
    if not queries:
        return None
    h = float(feature_frames)
    phi_p = features(motion.smooth, motion.slope, motion.curvature, h)
    p_step = float(np.sqrt(np.mean(np.diff(motion.smooth) ** 2)))
    S = len(queries)
    nodes: list[NDArray[np.int64]] = [np.empty(0, dtype=np.int64)] * S
    phi_q: list[NDArray[np.float64]] = [np.empty((0, 3))] * S
    qv: list[NDArray[np.float64]] = [np.empty(0)] * S
    by_span: dict[int, list[int]] = {}
    for s, qq in enumerate(queries):
        by_span.setdefault(qq.span, []).append(s)
    for span, group in by_span.items():  # queries of one span together: one gradient each
        Q = np.stack([queries[s].q for s in group])
        d1 = np.gradient(Q, axis=1)
        d2 = np.gradient(d1, axis=1)
        idx = node_indices(span, hmm_step)
        F = features(Q[:, idx], d1[:, idx], d2[:, idx], h)
        for row, s in enumerate(group):
            nodes[s], phi_q[s], qv[s] = idx, F[row], Q[row, idx]
    lams = []
    for qq in queries:
        qs = qq.segment.curve_step_rms
        lams.append(lam if lam is not None else (p_step / qs if qs > 0 and p_step > 0 else 1.0))
    ends = np.arange(motion.n)
    # Only states on runs still uncovered can take part in a new match: solve on those alone.
    states = ends
    breaks = None
    if free is not None and free.size == motion.n - 1 and np.mean(free) < 0.9:
        touch = np.zeros(motion.n, dtype=bool)
        touch[:-1] |= free
        touch[1:] |= free
        states = np.flatnonzero(touch)
        if states.size < 2:
            return None
        breaks = ~(free[states[:-1]] & (np.diff(states) == 1))
    bound = None
    if threshold is not None:
        bound = np.array([threshold * len(ix) * motion.range for ix in nodes])
    return _Prepared(motion, queries, phi_p, states, phi_q, qv, np.array(lams), nodes, breaks, bound)
