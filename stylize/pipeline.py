"""The stylization entry point: ``stylize(take, database, method=...)`` and its CLI.

Per curve, as in the paper: the example curves of the channel are segmented
(:mod:`stylize.segmentation`), every segment is compared with the motion
curve by the chosen matcher (:mod:`stylize.matchers`), matches are accepted
longest first without overlap (:mod:`stylize.coverage`) and the matched spans
are replaced by the warped artist keys, C1 at every join
(:mod:`stylize.warping`).  Coupled channels can share key times
(:mod:`stylize.couple`).

Thresholds (``threshold``; None picks the method's default)
    distance: RMS deviation per frame / channel range (default 0.06);
    sax: z-normalised Euclidean distance per sample, also the bound the
    MINDIST lower bound prunes with (default 0.45);
    hmm: Viterbi path cost per example node / channel range (default 0.12).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import multiprocessing
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from data_schema.report import Report, ReportFigures
from stylize.couple import couple, parse_groups
from stylize.coverage import Coverage
from stylize.errors import ToonfaceError
from stylize.matchers import MATCHERS, make_queries, motion_curve
from stylize.model import Curve, Database, Take
from stylize.segmentation import ExampleSegment, sample_curve, segment_dictionary
from stylize.warping import assemble

METHODS = ("distance", "sax", "hmm")
DESCRIPTION = (
    "Stylize a dense mocap take with hand-keyed example curves (Ruhland, Prasad & McDonnell 2017): "
    "the artist's keys, eases and timing on the performer's motion, with far fewer keys."
)
CHUNK = 24  # segments compared per round of the greedy coverage
DEFAULT_THRESHOLD = {"distance": 0.06, "sax": 0.45, "hmm": 0.12}
DEFAULT_AMPLITUDE = {"distance": "keep", "sax": "fit", "hmm": "fit"}


@dataclass(frozen=True)
class Params:
    """Every parameter of a stylization run (the CLI's options, same names).

    Common: ``k`` (minimum keys per segment, >= 2), ``split`` (salient|middle,
    see :mod:`stylize.segmentation`), ``scales`` (Keogh's ScalingFactors
    tried, each in 0.25..4), ``threshold`` (module docstring), ``search``
    (best|first, :mod:`stylize.coverage`), ``amplitude`` (keep|fit, None =
    method default, :mod:`stylize.warping`), ``gap_tolerance`` (fraction of
    the channel range a gap bridge may stray from the smoothed mocap before
    a breakdown key is added; None = no extra keys), ``smooth_frames``
    (Savitzky-Golay window for join values/tangents and HMM features; 0 =
    raw), ``emotion`` (use only examples of this emotion), ``any_channel``
    (match every example curve against every channel), ``skip_short``
    (skip example curves with fewer than k keys rather than fail),
    ``couple`` (groups of channels sharing key times, or "auto"), ``bounds``
    ("auto" keeps blendshape keys within [0, 1], None), ``reject`` (drop a
    match whose warped keys stray more than this fraction of the range, RMS)
    and ``overshoot`` (shorten handles rising above their interval by more
    than this fraction of the range); see :mod:`stylize.warping`.
    ``min_range`` (channel units): a channel whose mocap range is smaller is
    not matched, only bridged (tracker noise on an unused shape).
    distance: ``offset`` (mean|start|none).  sax: ``alphabet`` (3..10),
    ``paa`` (w, PAA segments, <= every query's length).  hmm: ``band`` (largest
    jump k - j per example node), ``hmm_step`` (motion frames between example
    nodes), ``feature_frames`` (h in phi = [p, h p', h^2 p'']), ``lam``
    (lambda, None = the paper's ratio of curve lengths).
    """

    k: int = 3
    split: str = "salient"
    scales: tuple[float, ...] = (0.8, 1.0, 1.25)
    threshold: float | None = None
    search: str = "best"
    amplitude: str | None = None
    gap_tolerance: float | None = 0.06
    smooth_frames: int = 7
    emotion: str | None = None
    any_channel: bool = False
    skip_short: bool = False
    couple: tuple[str, ...] = ()
    offset: str = "mean"
    alphabet: int = 5
    paa: int = 4
    band: int = 4
    hmm_step: int = 2
    feature_frames: float = 6.0
    lam: float | None = None
    gain_limits: tuple[float, float] = field(default=(0.25, 4.0))
    bounds: str | None = "auto"
    reject: float | None = 0.15
    min_range: float = 0.02
    overshoot: float | None = 0.05

    def resolved(self, method: str) -> Params:
        return dataclasses.replace(
            self,
            threshold=DEFAULT_THRESHOLD[method] if self.threshold is None else self.threshold,
            amplitude=DEFAULT_AMPLITUDE[method] if self.amplitude is None else self.amplitude,
        )

    def validate(self) -> None:
        """Raise :class:`ToonfaceError` naming the first parameter out of range."""

        def bad(msg: str) -> None:
            raise ToonfaceError(f"parameter {msg}")

        if not isinstance(self.k, int) or self.k < 2:
            bad(f"k={self.k!r}: a segment needs at least k >= 2 keys")
        if self.split not in ("salient", "middle"):
            bad(f"split={self.split!r}: use salient or middle")
        if not self.scales or any(not (0.25 <= s <= 4.0) for s in self.scales):
            bad(f"scales={self.scales!r}: each ScalingFactor must be in 0.25..4")
        if self.threshold is not None and not (np.isfinite(self.threshold) and self.threshold > 0):
            bad(f"threshold={self.threshold!r}: must be a positive number")
        if self.search not in ("best", "first"):
            bad(f"search={self.search!r}: use best or first")
        if self.amplitude not in (None, "keep", "fit"):
            bad(f"amplitude={self.amplitude!r}: use keep or fit")
        if self.gap_tolerance is not None and not self.gap_tolerance > 0:
            bad(f"gap_tolerance={self.gap_tolerance!r}: must be positive (or None)")
        if not isinstance(self.smooth_frames, int) or not 0 <= self.smooth_frames <= 61:
            bad(f"smooth_frames={self.smooth_frames!r}: use 0..61")
        if self.offset not in ("mean", "start", "none"):
            bad(f"offset={self.offset!r}: use mean, start or none")
        if not isinstance(self.alphabet, int) or not 3 <= self.alphabet <= 10:
            bad(f"alphabet={self.alphabet!r}: SAX alphabets have 3..10 symbols")
        if not isinstance(self.paa, int) or self.paa < 1:
            bad(f"paa={self.paa!r}: w must be a positive number of PAA segments")
        if not isinstance(self.band, int) or self.band < 1:
            bad(f"band={self.band!r}: the largest jump must be at least 1 frame")
        if not isinstance(self.hmm_step, int) or self.hmm_step < 1:
            bad(f"hmm_step={self.hmm_step!r}: must be at least 1 frame")
        if self.band < self.hmm_step:
            bad(f"band={self.band} < hmm_step={self.hmm_step}: the path could not keep pace")
        if not self.feature_frames > 0:
            bad(f"feature_frames={self.feature_frames!r}: must be positive")
        if self.lam is not None and not (np.isfinite(self.lam) and self.lam > 0):
            bad(f"lam={self.lam!r}: lambda must be positive (or None for the paper's ratio)")
        if not (np.isfinite(self.min_range) and self.min_range >= 0):
            bad(f"min_range={self.min_range!r}: must be a non-negative number (channel units)")
        for name in ("reject", "overshoot"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                bad(f"{name}={v!r}: must be a positive fraction of the range (or None)")
        if self.bounds not in (None, "auto"):
            bad(f"bounds={self.bounds!r}: use auto or None")
        lo, hi = self.gain_limits
        if not 0 < lo <= 1 <= hi:
            bad(f"gain_limits={self.gain_limits!r}: need 0 < low <= 1 <= high")

    def as_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["scales"] = list(self.scales)
        d["couple"] = list(self.couple)
        d["gain_limits"] = list(self.gain_limits)
        return d


def _deviation(before: Curve, after: Curve) -> tuple[float, int, float]:
    """(sum of squares, count, max) of the stylized curve's deviation at every mocap key."""
    d = sample_curve(after, before.times) - before.values
    return float(d @ d), int(d.size), float(np.abs(d).max()) if d.size else 0.0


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


def _check_paa(segments: list[ExampleSegment], fps: float, scale: float, paa: int) -> None:
    usable = [sg for sg in segments if sg.span_frames(fps, scale) >= 2]  # shorter ones make no query
    if not usable:
        return
    sg = min(usable, key=lambda sg: sg.span_frames(fps, scale))
    m = sg.span_frames(fps, scale) + 1
    if paa > m:
        raise ToonfaceError(
            f"parameter paa={paa}: w is larger than segment {sg.first}..{sg.last} of example curve "
            f"{sg.channel!r} of {sg.source} ({m} samples at scale {scale:g}); lower paa or raise k"
        )


def stylize_curve(
    curve: Curve, fps: float, database: Database, method: str, params: Params, path: str = ""
) -> tuple[Curve, int]:
    """One channel: (stylized curve, number of matches).  ``params`` must be resolved."""
    motion = motion_curve(curve, fps, smooth_frames=params.smooth_frames, path=path)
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
    if method == "sax" and segments:
        _check_paa(segments, fps, min(scales), params.paa)
    # A channel that hardly moves (tracker noise on a shape the face does not use) is not
    # matched: a bridge within gap_tolerance keys it, as an animator would leave it nearly flat.
    if segments and np.ptp(motion.p) > params.min_range:
        cov = Coverage(motion.n, threshold=float(params.threshold), search=params.search)
        matcher = MATCHERS[method]
        kw = params.as_dict()
        if method == "sax":
            kw["cache"] = {}
        tables: dict = {}
        for c0 in range(0, len(segments), CHUNK):
            gap = cov.largest_gap()
            if gap < 2:
                break
            # Only segments that can still fit somewhere are compared (longest first).
            chunk = [sg for sg in segments[c0 : c0 + CHUNK] if sg.span_frames(fps, min(scales)) <= gap]
            queries = make_queries(chunk, fps, gap + 1, scales, tables)
            if method == "hmm":
                kw["free"] = cov.used == 0
            if queries:
                cov.offer(matcher(motion, queries, **kw))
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


_SHARED: tuple | None = None  # what forked workers inherit (never pickled)


def _one_channel(name: str) -> tuple[str, Curve, int, float]:
    take, database, method, p, src = _SHARED  # type: ignore[misc]
    t0 = time.perf_counter()
    curve, n = stylize_curve(take.curves[name], take.fps, database, method, p, path=src)
    return name, curve, n, time.perf_counter() - t0


def _run_channels(take: Take, database: Database, method: str, p: Params, src: str, jobs: int):
    """Every channel through :func:`stylize_curve`, in ``jobs`` forked processes if more than 1."""
    global _SHARED
    _SHARED = (take, database, method, p, src)
    try:
        names = list(take.curves)
        if jobs == 1 or len(names) < 2 or "fork" not in multiprocessing.get_all_start_methods():
            return [_one_channel(n) for n in names]
        ctx = multiprocessing.get_context("fork")
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            return list(pool.map(_one_channel, names, chunksize=max(1, len(names) // (4 * jobs))))
    finally:
        _SHARED = None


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
    dev = {n: _deviation(take.curves[n], curves[n]) for n in take.curves}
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


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2, through run_cli
        raise ToonfaceError(f"stylize: {message}")


def _tolerance(text: str) -> float | None:
    return None if text.lower() == "none" else float(text)


def build_parser() -> argparse.ArgumentParser:
    """The ``toonface stylize`` argument parser (options are :class:`Params` fields)."""
    d = Params()
    ap = _Parser(
        prog="toonface stylize",
        description=DESCRIPTION,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    ap.add_argument("--take", required=True, help="the mocap take (any readable format)")
    ap.add_argument(
        "--database",
        nargs="+",
        metavar="FILE",
        help="example takes (hand-keyed); default: the embedded example database",
    )
    ap.add_argument("--method", choices=METHODS, default="distance")
    ap.add_argument("--out", required=True, help="the stylized take (format by extension)")
    ap.add_argument("--report", help="write the report JSON here")
    ap.add_argument("--plot", help="write a before/after PNG here")
    ap.add_argument(
        "--couple",
        action="append",
        default=[],
        metavar="A,B[,C]",
        help='channels that share key times (repeatable), or "auto" for left/right pairs',
    )
    ap.add_argument("--jobs", "-j", type=int, default=1, help="stylize channels in this many processes")
    g = ap.add_argument_group("matching")
    g.add_argument("-k", type=int, default=d.k, help="minimum keys per example segment")
    g.add_argument("--split", choices=("salient", "middle"), default=d.split)
    g.add_argument("--scales", type=float, nargs="+", default=list(d.scales), help="Keogh ScalingFactors")
    g.add_argument("--threshold", type=float, help="acceptance threshold (default: per method)")
    g.add_argument("--search", choices=("best", "first"), default=d.search)
    g.add_argument("--amplitude", choices=("keep", "fit"), help="default: keep (distance), fit (sax, hmm)")
    g.add_argument(
        "--gap-tolerance",
        type=_tolerance,
        default=d.gap_tolerance,
        help="fraction of range a gap bridge may stray before a key is added, or none",
    )
    g.add_argument(
        "--bounds",
        type=lambda x: None if x.lower() == "none" else x,
        default=d.bounds,
        choices=("auto", None),
        help="auto: keep blendshape keys within [0, 1]; none",
    )
    g.add_argument(
        "--reject",
        type=_tolerance,
        default=d.reject,
        help="drop matches straying more than this fraction of the range (RMS), or none",
    )
    g.add_argument(
        "--overshoot",
        type=_tolerance,
        default=d.overshoot,
        help="shorten handles overshooting by more than this fraction of the range, or none",
    )
    g.add_argument(
        "--min-range",
        type=float,
        default=d.min_range,
        help="channels moving less than this (channel units) are bridged, not matched",
    )
    g.add_argument("--smooth-frames", type=int, default=d.smooth_frames)
    g.add_argument("--emotion", help="use only examples of this emotion")
    g.add_argument("--any-channel", action="store_true", help="match every example curve on every channel")
    g.add_argument("--skip-short", action="store_true", help="skip example curves with fewer than k keys")
    g.add_argument("--offset", choices=("mean", "start", "none"), default=d.offset, help="distance only")
    g.add_argument("--alphabet", type=int, default=d.alphabet, help="SAX alphabet size (3..10)")
    g.add_argument("--paa", "-w", type=int, default=d.paa, help="SAX PAA segments w")
    g.add_argument("--band", type=int, default=d.band, help="HMM: largest jump per node")
    g.add_argument("--hmm-step", type=int, default=d.hmm_step, help="HMM: motion frames per node")
    g.add_argument("--feature-frames", type=float, default=d.feature_frames, help="HMM: h in phi")
    g.add_argument("--lam", type=float, help="HMM: lambda (default: the paper's length ratio)")
    return ap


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
