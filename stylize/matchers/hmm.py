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

from stylize.errors import ToonfaceError
from stylize.matchers import MotionCurve, Profile, Query
from stylize.matchers._viterbi_kernel import nearest_distances, viterbi_chains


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
    dtype : float type of the costs; :func:`profiles` uses float32 (chosen
        when the recursion was numpy, where it was a fifth faster; the same
        matches on the real take, the cost per node good to ~1e-6
        relative), the exactness tests float64.
    bound : (S,) optional; the largest path cost of interest per chain.  A
        state is dropped (its cost set to ``inf``) as soon as no path
        through it can end within it: its cost so far plus the smallest
        emission of each node still to come (transitions cost >= 0) exceeds
        ``bound`` (with a 1e-4 relative margin for rounding); a chain with no
        state left stops.  The costs, starts and paths of every end state
        within ``bound`` are those without a bound, exactly; the others are
        their own or ``inf``.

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
    and ``breaks`` are per motion curve).  Each chain's recursion is the
    compiled :func:`stylize.matchers._viterbi_kernel.viterbi_chain`; what is
    shared per motion curve (its features and jump costs in ``dtype``, the
    nearest features of the bound) is set up once.  Every chain's costs, first states
    and paths are those of :func:`viterbi_batch` on its own motion curve, to
    the bit.  Returned costs and starts have the length of the chain's
    motion curve.
    """
    S, K = len(q), len(ps)
    breaks = [None] * K if breaks is None else breaks
    mot = np.asarray(motion_of, dtype=np.int64)
    ms = np.array([x.size for x in ps], dtype=np.int64)
    m = int(ms.max())
    lens = np.array([len(x) for x in q], dtype=np.int64)
    D = max(min(band, m - 1), 1)
    # per motion curve, padded to m states: features and jump costs in dtype
    PM = np.full((K, 3, m), np.inf, dtype=dtype)
    JM = np.full((K, D, m), np.inf, dtype=dtype)
    for k, (pk, fp, bk) in enumerate(zip(ps, phi_ps, breaks, strict=True)):
        PM[k, :, : ms[k]] = fp.T
        J = _jump_costs(pk, band, bk, dtype)
        JM[k, : J.shape[0], : ms[k]] = J
    qoff = np.concatenate([[0], np.cumsum(lens)])
    PQ = np.concatenate([np.asarray(x, dtype=float).reshape(-1, 3) for x in phi_q]).astype(dtype)
    qall = np.concatenate([np.asarray(x, dtype=float) for x in q])
    dqf = np.repeat(np.asarray(lam, dtype=float), lens) * np.abs(np.diff(qall, prepend=0.0))
    dqf[qoff[:-1]] = 0.0  # each chain's first node has no step before it
    DQ = dqf.astype(dtype)
    use = bound is not None
    limit = _limits(PM, ms, mot, PQ, qoff, bound) if use else np.zeros(0)
    cost = np.empty((S, m), dtype=dtype)
    start = np.empty((S, m), dtype=np.int64)
    room = int(np.sum((lens - 1) * ms[mot]))
    backs = np.empty(room, dtype=np.int16)
    back_at = np.empty(S, dtype=np.int64)
    viterbi_chains(PM, JM, ms, mot, PQ, DQ, qoff, limit, use, cost, start, backs, back_at)

    def back(s: int, end: int) -> NDArray[np.int64]:
        n, M = int(lens[s]), int(ms[mot[s]])
        bk = backs[back_at[s] : back_at[s] + (n - 1) * M].reshape(n - 1, M)
        states = np.empty(n, dtype=np.int64)
        states[-1] = end
        for i in range(n - 1, 0, -1):
            states[i - 1] = states[i] - int(bk[i - 1, states[i]])
        return states

    return [cost[s, : ms[mot[s]]] for s in range(S)], [start[s, : ms[mot[s]]] for s in range(S)], back


def _jump_costs(
    p: NDArray[np.float64], band: int, breaks: NDArray[np.bool_] | None, dtype: type
) -> NDArray[np.float64]:
    """(D, M): ``|p(j) - p(j - d)|`` for jumps d = 1..D into state j, in ``dtype``; inf where
    ``j < d`` and where the jump crosses a break."""
    m = p.size
    D = max(min(band, m - 1), 0)
    J = np.full((D, m), np.inf, dtype=dtype)
    cb = np.concatenate([[0], np.cumsum(breaks)]) if breaks is not None and breaks.any() else None
    for d in range(1, D + 1):
        jd = np.abs(p[d:] - p[:-d]).astype(dtype)
        if cb is not None:
            jd = np.where(cb[d:] - cb[:-d] > 0, np.inf, jd).astype(dtype)
        J[d - 1, d:] = jd
    return J


def _limits(
    PM: NDArray[np.float64],
    ms: NDArray[np.int64],
    mot: NDArray[np.int64],
    PQ: NDArray[np.float64],
    qoff: NDArray[np.int64],
    bound: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Per chain node (the rows of ``PQ``), the largest cost so far that can still end within ``bound``.

    What nodes i+1.. still add is at least each node's smallest emission, its
    nearest motion feature (:func:`~stylize.matchers._viterbi_kernel.nearest_distances` on the
    very float values the costs use); transitions cost >= 0.  A 1e-4 relative margin covers rounding.
    """
    lens = np.diff(qoff)
    chain = np.repeat(np.arange(lens.size), lens)
    emin = np.zeros(PQ.shape[0])
    node_mot = mot[chain]
    for k in np.unique(mot):
        rows = np.flatnonzero(node_mot == k)
        emin[rows] = nearest_distances(PM[k, :, : ms[k]].T.astype(float), PQ[rows].astype(float))
    # rest[i] = sum of emin over the chain's nodes after i: a reversed running sum per chain
    # (on rows padded with zeros, as cumsum adds: in order), zero at each chain's last node
    local = np.arange(PQ.shape[0]) - np.repeat(qoff[:-1], lens)
    E = np.zeros((lens.size, int(lens.max())))
    E[chain, local] = emin
    tail = np.cumsum(E[:, ::-1], axis=1)[:, ::-1]
    rest = np.concatenate([tail[:, 1:], np.zeros((lens.size, 1))], axis=1)[chain, local]
    b = np.repeat(np.asarray(bound, dtype=float), lens)
    return b * (1.0 + 1e-4) + 1e-12 - rest * (1.0 - 1e-4)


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
    ``threshold`` (the coverage's), a path that can no longer come within
    it is dropped early (``bound`` of :func:`viterbi_batch`): some distances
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


def _gradient_runs(
    f: NDArray[np.float64], first: NDArray[np.int64], last: NDArray[np.int64]
) -> NDArray[np.float64]:
    """``np.gradient`` of each run ``f[first[r]:last[r] + 1]`` (at least 2 samples), all at once."""
    g = np.empty_like(f)
    g[1:-1] = (f[2:] - f[:-2]) / 2.0
    g[first] = (f[first + 1] - f[first]) / 1.0
    g[last] = (f[last] - f[last - 1]) / 1.0
    return g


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
    # every query's derivatives in one pass over their samples laid end to end: np.gradient's
    # central differences inside, one-sided ones at each query's ends (the same arithmetic)
    sizes = np.array([qq.m for qq in queries])
    first = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    last = first + sizes - 1
    flat = np.concatenate([qq.q for qq in queries])
    d1 = _gradient_runs(flat, first, last)
    d2 = _gradient_runs(d1, first, last)
    node_of = [node_indices(qq.span, hmm_step) for qq in queries]
    at = np.concatenate([ix + f for ix, f in zip(node_of, first, strict=True)])
    F = features(flat[at], d1[at], d2[at], h)
    qall = flat[at]
    o = 0
    for s, ix in enumerate(node_of):
        nodes[s], phi_q[s], qv[s] = ix, F[o : o + ix.size], qall[o : o + ix.size]
        o += ix.size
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
