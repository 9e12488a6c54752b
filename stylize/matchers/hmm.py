"""Third approach: HMM solved by the Viterbi algorithm (paper, "Third Approach").

The example segment Q forms the chain: its nodes are ``n`` points of the
segment, one every ``hmm_step`` motion frames; the states are the frames of
the motion curve P.  With features

    phi(x) = [x, h x', h^2 x'']           (paper's phi; h = ``feature_frames``
                                           puts the derivatives on the value's scale)

the emission cost is ``E(i, j) = ||phi(q(i)) - phi(p(j))||`` and the
transition cost from state j at node i to state k at node i+1 is

    T(i, j, k) = | |p(j) - p(k)| - lambda |q(i) - q(i+1)| |   for k > j, infinite otherwise

with lambda the ratio of the motion and example curves' lengths; ``lam``
overrides it.  The most probable (least-cost) state sequence is a smooth,
monotonic correspondence of example points to motion frames.

The two forms (``hmm_form``)
    ``"free"`` (today's default): lambda is the ratio of the curves' RMS
    increments per motion frame, ``sqrt(mean dp^2) / sqrt(mean dq^2)``, so
    that curves of different durations compare, and the band (below) is part
    of the model: no jump is longer.  ``"paper"``: lambda as the paper defines
    it, the ratio of sums

        lambda = sqrt(sum_i (p(i) - p(i+1))^2) / sqrt(sum_j (q(j) - q(j+1))^2)   (paper, eq. for lambda)

    over the whole motion curve P (its smoothed samples, every frame) and the
    whole example curve Q the segment was cut from (sampled once per motion
    frame, as the free form samples it) (:func:`paper_lambda`); and T is finite
    for every forward jump k > j, the band only the largest jump the banded
    recursion considers, so the form is exact when ``band >= M - 1``
    (tests/test_matchers_paper_forms.py,
    ``test_paper_form_with_a_full_band_is_the_exact_viterbi``).  In both forms
    I = [1, 0, ..., 0] as below: every path starts at the chain's first node.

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
    ``band >= M - 1`` (in the paper form the band is only that truncation).
    Equal costs go to the longest jump (the earliest previous state), as in
    the reference ``tests/naive/viterbi.py``.

Threshold scale: path cost per node divided by the channel's range.

This module is the matcher: it makes the chains of a motion curve's
queries (:func:`_prepare`: nodes, features, lambda, the states of the
uncovered runs and the bound of ``threshold``) and reads each query's
:class:`~stylize.queries.Profile` off its chain's costs and paths
(:meth:`_Prepared.finish`).  The features and the banded Viterbi over the
chains are :mod:`stylize.matchers.hmm_chains` (with its own guarantees);
:func:`viterbi_batch`, :func:`viterbi_multi`, :func:`features` and
:func:`node_indices` are importable from here too.

Guarantees, each checked in tests/test_matchers_hmm.py:

- a planted copy of the example, stretched 1.5x, is the best match, with an
  increasing time map (``test_profiles_find_a_planted_stretched_copy``);
- :func:`profiles_many` gives each request the profiles :func:`profiles`
  gives it: the test compares the distances, starts and time maps of every
  span within the threshold, to the bit
  (``test_lock_step_of_several_motion_curves_equals_one_at_a_time``);
- the paper form's lambda is the paper's formula computed term by term
  (tests/naive/viterbi.py, ``paper_lambda``) to 1e-12, and with ``lam`` given
  the two forms are the same to the bit
  (tests/test_matchers_paper_forms.py, ``test_paper_lambda_is_the_ratio_of_sums``,
  ``test_the_forms_differ_only_in_lambda_at_one_band``).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from common.errors import ToonfaceError
from stylize.matchers.hmm_chains import features, node_indices, viterbi_batch, viterbi_multi
from stylize.motion import MotionCurve
from stylize.params import Params
from stylize.queries import Profile, Query
from stylize.segmentation import ExampleSegment

#: the Params fields this matcher reads (stylize.matchers.Matcher); defaults are Params'
PARAMETERS: tuple[str, ...] = ("band", "hmm_step", "feature_frames", "lam", "threshold", "hmm_form")
TAKES_FREE = True  # it solves the chains on the runs the coverage has not covered
_D = Params()
FORMS = ("free", "paper")


def paper_lambda(p: NDArray[np.float64], segment: ExampleSegment) -> float:
    """The paper's lambda: ``sqrt(sum dp^2) / sqrt(sum dq^2)`` (module docstring; 1 if either is 0).

    ``p`` are the motion curve's samples; q is ``segment``'s whole example curve sampled
    once per motion frame (the samples of :func:`stylize.segmentation.step_rms`, whose RMS
    ``segment.curve_step_rms`` is: the sum is that RMS squared times the increments).
    """
    p_len = float(np.sqrt(np.sum(np.diff(p) ** 2)))
    curve = segment.parent
    if len(curve) < 2:
        return 1.0
    n_q = max(2, round((curve.end - curve.start) / segment.fps * segment.motion_fps) + 1)
    q_len = segment.curve_step_rms * float(np.sqrt(n_q - 1))
    return p_len / q_len if q_len > 0 and p_len > 0 else 1.0


def profiles(
    motion: MotionCurve,
    queries: Sequence[Query],
    *,
    band: int = _D.band,
    hmm_step: int = _D.hmm_step,
    feature_frames: float = _D.feature_frames,
    lam: float | None = _D.lam,
    free: NDArray[np.bool_] | None = None,
    threshold: float | None = None,
    hmm_form: str = _D.hmm_form,
) -> list[Profile]:
    """Viterbi profiles: for every query and end frame, the best path's cost per node / range.

    ``hmm_form`` is "free" or "paper" (module docstring).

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
    prep = _prepare(motion, queries, band, hmm_step, feature_frames, lam, free, threshold, hmm_form)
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
    names = (*PARAMETERS, "free")  # the keywords of _prepare
    for motion, queries, kw in requests:
        o = {k: kw[k] for k in names if k in kw}
        bands.add(o.get("band", _D.band))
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
    band: int = _D.band,
    hmm_step: int = _D.hmm_step,
    feature_frames: float = _D.feature_frames,
    lam: float | None = _D.lam,
    free: NDArray[np.bool_] | None = None,
    threshold: float | None = None,
    hmm_form: str = _D.hmm_form,
) -> _Prepared | None:
    """Chains, states, breaks and bound of :func:`profiles` (None if there is nothing to solve)."""
    if band < 1 or hmm_step < 1:
        raise ToonfaceError(f"HMM: band ({band}) and hmm_step ({hmm_step}) must be at least 1")
    if hmm_form not in FORMS:
        raise ToonfaceError(f"HMM: unknown hmm_form {hmm_form!r} (use {' or '.join(FORMS)})")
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
        if lam is not None:
            lams.append(lam)
        elif hmm_form == "paper":
            lams.append(paper_lambda(motion.smooth, qq.segment))
        else:
            qs = qq.segment.curve_step_rms
            lams.append(p_step / qs if qs > 0 and p_step > 0 else 1.0)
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
