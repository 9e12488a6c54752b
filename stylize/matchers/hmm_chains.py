"""The HMM's chains and their banded Viterbi, on plain arrays (paper, "Third Approach").

A chain is made of the nodes of one example segment: ``n`` of its points,
about one every ``hmm_step`` motion frames, both ends in
(:func:`node_indices`).  Its states are the frames of one motion curve.
Nodes and states are compared by their features

    phi(x) = [x, h x', h^2 x'']           (:func:`features`)

:func:`viterbi_batch` solves several chains against one motion curve,
:func:`viterbi_multi` chains against several motion curves in one lock-step
pass.  Both set up, per motion curve, the jump costs ``|p(j) - p(j - d)|``
(:func:`_jump_costs`) and, per node, the limits of the bound
(:func:`_limits`); the recursion itself is the compiled
:func:`stylize.matchers._viterbi_kernel.viterbi_chains`.  Nothing here
reads motion curves, queries or profiles: :mod:`stylize.matchers.hmm` builds
the chains from those and reads the profiles off the costs.

Guarantees, each checked in tests/test_matchers_hmm.py:

- with ``band >= M - 1`` the costs, first states and paths are those of the
  full O(n M^2) Viterbi of tests/naive/viterbi.py
  (``test_full_band_is_the_exact_viterbi``);
- a narrower band costs no less, and its paths jump 1..band states
  (``test_a_narrow_band_costs_no_less_and_paths_are_monotonic``);
- float32 costs agree with float64 ones to 1e-5 relative, with the same
  best end state, first state and path (``test_float32_costs_agree_with_float64``);
- a ``bound`` leaves every end state within it as it is without one
  (``test_a_bound_drops_only_paths_that_cannot_come_within_it``);
- :func:`viterbi_multi` equals the numpy recursion of
  tests/naive/viterbi_numpy.py to the bit, with and without a bound
  (``test_compiled_recursion_equals_the_numpy_form_to_the_bit``).
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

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
    dtype : float type of the costs: float32 in
        :func:`stylize.matchers.hmm.profiles` (the same matches as float64 on
        the real take, the cost per node good to ~1e-6 relative), float64 in
        the exactness tests.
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
    backs = np.empty(room, dtype=back_dtype(D))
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


def back_dtype(D: int) -> type:
    """The back pointers' type: int16 holds jumps up to 32767, int32 beyond (a band that wide)."""
    return np.int16 if D <= np.iinfo(np.int16).max else np.int32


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
