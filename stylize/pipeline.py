"""The stylization entry point: ``stylize(take, database, method=...)`` and its CLI.

Per curve, as in the paper: the example curves of the channel are segmented
(:mod:`stylize.segmentation`), every segment is compared with the motion
curve by the chosen matcher (:mod:`stylize.matchers`), matches are accepted
longest first without overlap (:mod:`stylize.coverage`) and the matched spans
are replaced by the warped artist keys, C1 at every join
(:mod:`stylize.warping`); with the HMM the channels' rounds run in lock step
(one Viterbi pass per round for all channels, the same results).  Coupled channels can share key times
(:mod:`stylize.couple`).  The parameters (:class:`Params`, their thresholds'
scales) and the CLI's argument parser live in :mod:`stylize.params` and are
importable from here too.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import multiprocessing
import time
from collections.abc import Generator
from pathlib import Path
from typing import Any

import numpy as np

from data_schema.report import Report, ReportFigures
from stylize.couple import couple, parse_groups
from stylize.coverage import Coverage
from stylize.errors import ToonfaceError
from stylize.evaluate_many import evaluate_curves
from stylize.matchers import MATCHERS, MotionCurve, Profile, Query, make_queries, motion_curve, motion_curves
from stylize.model import Curve, Database, Take
from stylize.params import (
    DEFAULT_AMPLITUDE,
    DEFAULT_THRESHOLD,
    DESCRIPTION,
    METHODS,
    Params,
    build_parser,
)
from stylize.segmentation import ExampleSegment, segment_dictionary, span_table
from stylize.warping import assemble

__all__ = [
    "CHUNK",
    "DEFAULT_AMPLITUDE",
    "DEFAULT_THRESHOLD",
    "DESCRIPTION",
    "METHODS",
    "Params",
    "build_parser",
    "main_stylize",
    "stylize",
    "stylize_curve",
]

CHUNK = 24  # segments compared per round of the greedy coverage


def _deviations(before: dict[str, Curve], after: dict[str, Curve]) -> dict[str, tuple[float, int, float]]:
    """Per channel (sum of squares, count, max) of the stylized curve's deviation at every mocap key.

    The stylized curves are evaluated in one pass (:mod:`stylize.evaluate_many`, the values of
    ``Curve.evaluate`` to the bit).
    """
    names = list(before)
    vals = evaluate_curves([after[n] for n in names], [before[n].times for n in names])
    out = {}
    for n, v in zip(names, vals, strict=True):
        d = v - before[n].values
        out[n] = (float(d @ d), int(d.size), float(np.abs(d).max()) if d.size else 0.0)
    return out


def _figures(
    k_in: int, k_out: int, dev: list[tuple[float, int, float]], matches: int, seconds: float
) -> ReportFigures:
    sq = sum(x[0] for x in dev)
    n = sum(x[1] for x in dev)
    return ReportFigures(
        keys_in=k_in,
        keys_out=k_out,
        reduction=1.0 - k_out / k_in if k_in else 0.0,
        rms=float(np.sqrt(sq / n)) if n else 0.0,
        max_dev=max((x[2] for x in dev), default=0.0),
        matches=matches,
        seconds=seconds,
    )


def _check_paa(segments: list[ExampleSegment], spans: np.ndarray, scale: float, paa: int) -> None:
    """``paa`` fits the shortest query: ``spans`` are the segments' span_frames at ``scale``."""
    usable = np.flatnonzero(spans >= 2)  # shorter ones make no query
    if not usable.size:
        return
    i = int(usable[np.argmin(spans[usable])])  # the first of the shortest
    sg, m = segments[i], int(spans[i]) + 1
    if paa > m:
        raise ToonfaceError(
            f"parameter paa={paa}: w is larger than segment {sg.first}..{sg.last} of example curve "
            f"{sg.channel!r} of {sg.source} ({m} samples at scale {scale:g}); lower paa or raise k"
        )


def stylize_curve(
    curve: Curve,
    fps: float,
    database: Database,
    method: str,
    params: Params,
    path: str = "",
    motion: MotionCurve | None = None,
) -> tuple[Curve, int]:
    """One channel: (stylized curve, number of matches).  ``params`` must be resolved; ``motion``
    (optional) is the curve's :func:`~stylize.matchers.motion_curve` if already made."""
    steps = _curve_steps(curve, fps, database, method, params, path, motion)
    matcher = MATCHERS[method]
    try:
        request = next(steps)
        while True:
            motion, queries, kw = request
            request = steps.send(matcher(motion, queries, **kw))
    except StopIteration as stop:
        return stop.value


def _curve_steps(
    curve: Curve,
    fps: float,
    database: Database,
    method: str,
    params: Params,
    path: str = "",
    motion: MotionCurve | None = None,
) -> Generator[tuple[MotionCurve, list[Query], dict], list[Profile], tuple[Curve, int]]:
    """:func:`stylize_curve` as a generator: yields each round's ``(motion, queries, keywords)``
    for the matcher and is sent its profiles, so that a driver can run the rounds of several
    channels in lock step (one matcher call for all of them); returns (curve, matches)."""
    if motion is None:
        motion = motion_curve(
            curve, fps, smooth_frames=params.smooth_frames, path=path, curvature=method == "hmm"
        )
    segments = segment_dictionary(
        database,
        curve.name,
        k=params.k,
        split=params.split,
        emotion=params.emotion,
        motion_fps=fps,
        any_channel=params.any_channel,
        skip_short=params.skip_short,
    )
    matches = []
    # The HMM's path does its own time scaling: one query per segment.
    scales = (1.0,) if method == "hmm" else params.scales
    if segments:
        spans = span_table(segments, fps, scales)  # every segment's span at every scale, once
        shortest = spans[:, list(scales).index(min(scales))]
    if method == "sax" and segments:
        _check_paa(segments, shortest, min(scales), params.paa)
    # A channel that hardly moves (tracker noise on a shape the face does not use) is not
    # matched: a bridge within gap_tolerance keys it, as an animator would leave it nearly flat.
    if segments and np.ptp(motion.p) > params.min_range:
        cov = Coverage(motion.n, threshold=float(params.threshold), search=params.search)
        kw = params.as_dict()
        tables: dict = {}
        for c0 in range(0, len(segments), CHUNK):
            gap = cov.largest_gap()
            if gap < 2:
                break
            # Only segments that can still fit somewhere are compared (longest first).
            fit = c0 + np.flatnonzero(shortest[c0 : c0 + CHUNK] <= gap)
            chunk = [segments[i] for i in fit.tolist()]
            queries = make_queries(chunk, fps, gap + 1, scales, tables, spans[fit])
            if queries:
                if method in ("hmm", "distance"):  # spans over covered edges are not computed
                    kw = dict(kw, free=cov.used == 0)
                cov.offer((yield motion, queries, kw))
        matches = cov.result()
    out, kept = assemble(
        motion,
        matches,
        amplitude=str(params.amplitude),
        gap_tolerance=params.gap_tolerance,
        gain_limits=params.gain_limits,
        bounds=params.bounds,
        reject=params.reject,
        overshoot=params.overshoot,
    )
    return out, len(kept)


def _lock_step(take: Take, database: Database, method: str, p: Params, src: str, motions: dict):
    """Every channel's rounds in lock step: one :func:`stylize.matchers.hmm.profiles_many`
    (one Viterbi pass) per round for all channels still matching; identical results."""
    from stylize.matchers.hmm import profiles_many

    names = list(take.curves)
    secs = dict.fromkeys(names, 0.0)
    results: dict[str, tuple[Curve, int]] = {}
    gens, pending = {}, {}
    for n in names:
        t = time.perf_counter()
        g = _curve_steps(take.curves[n], take.fps, database, method, p, src, motions[n])
        try:
            pending[n] = next(g)
            gens[n] = g
        except StopIteration as stop:
            results[n] = stop.value
        secs[n] += time.perf_counter() - t
    while pending:
        t = time.perf_counter()
        order = list(pending)
        outs = profiles_many([pending[n] for n in order])
        # the shared pass's time is split evenly among its channels in the report's seconds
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


_SHARED: tuple | None = None  # what forked workers inherit (never pickled)


def _one_channel(name: str) -> tuple[str, Curve, int, float]:
    take, database, method, p, src, motions = _SHARED  # type: ignore[misc]
    t0 = time.perf_counter()
    curve, n = stylize_curve(take.curves[name], take.fps, database, method, p, src, motions[name])
    return name, curve, n, time.perf_counter() - t0


def _run_channels(take: Take, database: Database, method: str, p: Params, src: str, jobs: int):
    """Every channel through :func:`stylize_curve`, in ``jobs`` forked processes if more than 1.

    The channels' motion curves are made first, all together
    (:func:`~stylize.matchers.motion_curves`); that time is shared evenly in
    the channels' seconds.
    """
    global _SHARED
    names = list(take.curves)
    t0 = time.perf_counter()
    made = motion_curves(
        [take.curves[n] for n in names],
        take.fps,
        smooth_frames=p.smooth_frames,
        path=src,
        curvature=method == "hmm",
    )
    motions = dict(zip(names, made, strict=True))
    share = (time.perf_counter() - t0) / max(len(names), 1)
    _SHARED = (take, database, method, p, src, motions)
    try:
        if method == "hmm" and jobs == 1:
            out = _lock_step(take, database, method, p, src, motions)
        elif jobs == 1 or len(names) < 2 or "fork" not in multiprocessing.get_all_start_methods():
            out = [_one_channel(n) for n in names]
        else:
            ctx = multiprocessing.get_context("fork")
            with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
                out = list(pool.map(_one_channel, names, chunksize=max(1, len(names) // (4 * jobs))))
    finally:
        _SHARED = None
    return [(n, c, k, secs + share) for n, c, k, secs in out]


def stylize(
    take: Take,
    database: Database,
    method: str = "distance",
    *,
    take_name: str | None = None,
    database_names: list[str] | None = None,
    jobs: int = 1,
    **params: Any,
) -> tuple[Take, Report]:
    """Stylize a dense mocap take against a database of hand-keyed example takes.

    Parameters
    ----------
    take : Take
        Dense mocap (a key per frame on every channel).
    database : Database
        Example (artist-keyed) takes.
    method : {"distance", "sax", "hmm"}
    take_name, database_names : optional
        What the report calls the take and the database.
    jobs : int
        Channels stylized in this many processes at once (forked; results
        are identical to ``jobs=1``).  Leave 1 when an outer executor
        already runs one stylization per core.
    **params
        Any field of :class:`Params`.

    Returns
    -------
    (Take, Report)
        The stylized take (same channels, fps and rig) and its report.

    Raises
    ------
    ToonfaceError
        Unknown method or parameter, a parameter out of range, an empty
        database, no channel in common, a take with NaNs or gaps, an example
        curve shorter than ``k``.
    """
    t_start = time.perf_counter()
    if method not in METHODS:
        raise ToonfaceError(f"unknown method {method!r} (use {', '.join(METHODS)})")
    names = {f.name for f in dataclasses.fields(Params)}
    unknown = sorted(set(params) - names)
    if unknown:
        raise ToonfaceError(f"unknown parameter {unknown[0]!r} (known: {', '.join(sorted(names))})")
    if "scales" in params:
        params["scales"] = tuple(params["scales"])
    if "couple" in params:
        params["couple"] = tuple(params["couple"])
    p = Params(**params)
    p.validate()
    p = p.resolved(method)
    src = take_name or str(take.meta.get("source") or take.meta.get("name") or "<take>")
    if not database.takes or not any(tk.curves for tk in database.takes):
        raise ToonfaceError("the example database is empty: give at least one example take")
    if p.emotion is not None and p.emotion not in database.emotions:
        raise ToonfaceError(
            f"the database has no example of emotion {p.emotion!r} "
            f"(it has {', '.join(database.emotions) or 'none'})"
        )
    if not take.curves:
        raise ToonfaceError(f"{src}: the take has no channels")
    common = [c for c in take.channels if c in set(database.channels)]
    if not common and not p.any_channel:
        raise ToonfaceError(
            f"{src}: no channel in common with the database (take: {', '.join(take.channels[:4])}...; "
            f"database: {', '.join(database.channels[:4])}...); use matching channel names or any_channel"
        )
    groups = parse_groups(p.couple, take.channels)
    curves: dict[str, Curve] = {}
    counts: dict[str, tuple[int, float]] = {}
    if not isinstance(jobs, int) or jobs < 1:
        raise ToonfaceError(f"parameter jobs={jobs!r}: must be a positive number of processes")
    for name, curve, n, secs in _run_channels(take, database, method, p, src, jobs):
        curves[name] = curve
        counts[name] = (n, secs)
    curves = couple(curves, groups)
    seconds = time.perf_counter() - t_start
    dev = _deviations(take.curves, curves)
    channels = {n: _figures(len(take.curves[n]), len(curves[n]), [dev[n]], *counts[n]) for n in take.curves}
    total = _figures(
        take.key_count,
        sum(len(curves[n]) for n in take.curves),
        list(dev.values()),
        sum(v[0] for v in counts.values()),
        seconds,
    )
    meta = dict(take.meta)
    meta.update({"stylized": method, "stylized_from": src})
    out = Take(curves, take.fps, take.rig, meta)
    report = Report(
        method=method,
        take=src,
        database=database_names or ["<database>"],
        params=p.as_dict(),
        total=total,
        channels=channels,
    )
    return out, report


def main_stylize(argv: list[str] | None = None) -> int:
    """``toonface stylize ...`` (``argv`` after the word ``stylize``)."""
    from stylize import examples
    from stylize.atomic import atomic_write
    from stylize.formats import WRITE_EXTENSIONS, read_take, write_take

    args = build_parser().parse_args(argv)
    outs = [Path(args.out)] + [Path(x) for x in (args.report, args.plot) if x]
    for o in outs:
        if not (o.parent if str(o.parent) else Path(".")).is_dir():
            raise ToonfaceError("output folder does not exist", path=o.parent)
    if Path(args.out).suffix.lower() not in WRITE_EXTENSIONS:
        raise ToonfaceError(f"cannot write this format (use {', '.join(WRITE_EXTENSIONS)})", path=args.out)
    if args.plot and Path(args.plot).suffix.lower() != ".png":
        raise ToonfaceError("--plot writes a PNG", path=args.plot)
    params = {f.name: getattr(args, f.name) for f in dataclasses.fields(Params) if hasattr(args, f.name)}
    params["couple"] = tuple(args.couple)
    params["scales"] = tuple(args.scales)
    Params(**params).validate()  # before reading anything
    take = read_take(args.take)
    if args.database:
        database = Database([read_take(f) for f in args.database])
        names = list(args.database)
    else:
        database = examples.load_database()
        names = [examples.NAME]
    out, report = stylize(
        take, database, args.method, take_name=args.take, database_names=names, jobs=args.jobs, **params
    )
    write_take(out, args.out)
    if args.report:
        with atomic_write(args.report) as fh:
            fh.write(report.to_json())
    if args.plot:
        from stylize.plot import plot_takes

        plot_takes(
            {"mocap": take, args.method: out},
            args.plot,
            title=f"{Path(args.take).name}: {args.method}, {report.total.reduction:.0%} fewer keys",
        )
    t = report.total
    print(
        f"{args.method}: {t.keys_in} -> {t.keys_out} keys ({t.reduction:.1%} fewer), rms {t.rms:.4g}, "
        f"max dev {t.max_dev:.4g}, {t.matches} matches, {t.seconds:.2f} s -> {args.out}"
    )
    return 0
