"""One driver for every method: the channels' matching rounds, on one worker or many.

Each channel's stylization is a generator (:func:`stylize.pipeline.curve_steps`)
that yields one matcher request per round of the greedy coverage and is sent
the profiles back.  :func:`run_channels` runs the rounds of all channels in
lock step: each round's pending requests go to the matcher at once
(:meth:`~stylize.matchers.Matcher.profiles_many`; one Viterbi pass for the
HMM, a call per channel for the others).  With ``jobs > 1`` the channels are
split into contiguous chunks run in forked workers, each in lock step; a
matcher's ``profiles_many`` equals its ``profiles`` request by request, so the
results do not depend on ``jobs`` (``tests/test_stylize.py`` checks jobs 1 and 2).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import time
from collections.abc import Callable, Generator, Sequence

from curves.model import Curve
from stylize.matchers import Matcher, Request
from stylize.queries import Profile
from stylize.report import ChannelResult, Spans

__all__ = ["ChannelResult", "ChannelSteps", "run_channels"]

ChannelSteps = Generator[Request, list[Profile], tuple[Curve, Spans]]
StepsOf = Callable[[str], ChannelSteps]


def lock_step(names: Sequence[str], steps_of: StepsOf, matcher: Matcher | None) -> list[ChannelResult]:
    """Every channel of ``names`` in lock step; a shared call's time is split evenly among its channels."""
    secs = dict.fromkeys(names, 0.0)
    results: dict[str, tuple[Curve, Spans]] = {}
    gens: dict[str, ChannelSteps] = {}
    pending: dict[str, Request] = {}
    for n in names:
        t = time.perf_counter()
        g = steps_of(n)
        try:
            pending[n] = next(g)
            gens[n] = g
        except StopIteration as stop:
            results[n] = stop.value
        secs[n] += time.perf_counter() - t
    while pending:
        t = time.perf_counter()
        order = list(pending)
        assert matcher is not None, "a channel without a matcher asked for profiles"
        outs = matcher.profiles_many([pending[n] for n in order])
        share = (time.perf_counter() - t) / len(order)
        nxt = {}
        for n, prof in zip(order, outs, strict=True):
            t = time.perf_counter()
            try:
                nxt[n] = gens[n].send(prof)
            except StopIteration as stop:
                results[n] = stop.value
            secs[n] += time.perf_counter() - t + share
        pending = nxt
    return [(n, results[n][0], results[n][1], secs[n]) for n in names]


_WORKER: tuple[StepsOf, Matcher | None] | None = None  # set in each forked worker by _install


def _install(steps_of: StepsOf, matcher: Matcher | None) -> None:
    global _WORKER
    _WORKER = (steps_of, matcher)


def _work(names: Sequence[str]) -> list[ChannelResult]:
    assert _WORKER is not None
    return lock_step(names, *_WORKER)


def run_channels(
    names: Sequence[str], steps_of: StepsOf, matcher: Matcher, jobs: int = 1
) -> list[ChannelResult]:
    """Every channel's result, in the order of ``names``, from ``jobs`` workers.

    Workers are forked, so ``steps_of`` (a closure over the take and the
    database) is inherited, never pickled; where fork is unavailable the
    channels run here.
    """
    names = list(names)
    if jobs == 1 or len(names) < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return lock_step(names, steps_of, matcher)
    n_chunks = min(len(names), 4 * jobs)
    size = -(-len(names) // n_chunks)
    chunks = [names[i : i + size] for i in range(0, len(names), size)]
    ctx = multiprocessing.get_context("fork")
    with concurrent.futures.ProcessPoolExecutor(
        max_workers=jobs, mp_context=ctx, initializer=_install, initargs=(steps_of, matcher)
    ) as pool:
        return [r for part in pool.map(_work, chunks) for r in part]
