"""Every method beside what a user would pick instead, at equal key counts, on one mocap take.

:func:`compare_take` runs, for each matcher ``m`` (distance, SAX, HMM):
``m`` itself; ``bridge`` with its gap tolerance bisected until its key count
is within ``KEY_TOLERANCE`` of ``m``'s (or as close as it gets); Blender's
Decimate and the Cartoon Animation Filter keeping ``m``'s key count on every
channel.  Then, for the frontier of style distance against RMS, each method
again with its own knob scaled by every ``sweep`` multiplier: a matcher's
threshold, bridge's gap tolerance, Decimate's and the filter's key counts
(those of the first matcher).  Every output is measured by
:func:`stylize.evaluate.measure` against the take and the library.  All the
Blender work of a take is one child process.  ``tests/test_compare.py``
checks the equal key counts and the rows.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

from curves.model import Database, Take
from data_schema.report import Report
from stylize.baselines.blender import run_blender_baselines
from stylize.couple import parse_groups
from stylize.evaluate import measure
from stylize.params import DEFAULT_THRESHOLD, Params
from stylize.pipeline import stylize
from stylize.report import stylized_result
from stylize.style import StyleFeatures

__all__ = ["KEY_TOLERANCE", "bridge_at_keys", "compare_take"]

KEY_TOLERANCE = 0.05  # "equal key count": within 5 %


def bridge_at_keys(
    take: Take, database: Database, target: int, params: Mapping[str, Any], steps: int = 10
) -> tuple[Take, Report]:
    """``bridge`` with the gap tolerance whose key count is nearest ``target`` (bisection in log).

    With holds on (``hold_tolerance``), the hold tolerance moves in proportion to the gap
    tolerance: a hold is keyed within the bridge's own tolerance, and the holds, not the gap
    tolerance, would otherwise bound the bridge's key count from below.
    """
    p = Params(**params)
    hold_ratio = None
    if p.hold_tolerance is not None and p.gap_tolerance is not None:
        hold_ratio = p.hold_tolerance / p.gap_tolerance
    lo, hi = math.log(1e-3), math.log(2.0)
    best: tuple[int, tuple[Take, Report]] | None = None
    for _ in range(steps):
        mid = (lo + hi) / 2
        knobs: dict[str, Any] = {"gap_tolerance": math.exp(mid)}
        if hold_ratio is not None:
            knobs["hold_tolerance"] = hold_ratio * math.exp(mid)
        out = stylize(take, database, "bridge", **{**params, **knobs})
        keys = out[1].total.keys_out
        if best is None or abs(keys - target) < abs(best[0] - target):
            best = (keys, out)
        if abs(keys - target) <= KEY_TOLERANCE * target / 2:
            break
        if keys > target:  # too many keys: allow more deviation
            lo = mid
        else:
            hi = mid
    assert best is not None
    return best[1]


def _row(group: str, method: str, mult: float, out: Take, rep: Report, mocap: Take,
         library: StyleFeatures, name: str) -> dict[str, Any]:  # fmt: skip
    r = measure(out, mocap, library, name).model_dump(exclude={"channels", "name", "method"})
    return {"group": group, "method": method, "multiplier": mult, **r, "seconds": rep.total.seconds}


def _baselines(take: Take, requests: list[tuple[str, Params]], source: str) -> list[tuple[Take, Report]]:
    t0 = time.perf_counter()
    results = run_blender_baselines(take, requests, source)
    groups = parse_groups((), take.channels)
    return [
        stylized_result(take, method, p, source, res, groups, None, t0)
        for (method, p), res in zip(requests, results, strict=True)
    ]


def compare_take(
    take: Take,
    database: Database,
    library: StyleFeatures,
    matcher_params: Mapping[str, Mapping[str, Any]],
    *,
    baselines: Sequence[str] = ("bridge", "decimate", "cartoon"),
    sweep: Sequence[float] = (),
    mains: Mapping[str, tuple[Take, Report]] | None = None,
    name: str = "<take>",
) -> list[dict[str, Any]]:
    """The comparison rows of one take (module docstring): one dict of measures per output."""
    rows: list[dict[str, Any]] = []
    main: dict[str, tuple[Take, Report]] = {}
    for m, params in matcher_params.items():
        main[m] = mains[m] if mains and m in mains else stylize(take, database, m, **params)
        rows.append(_row(m, m, 1.0, *main[m], take, library, name))
        if "bridge" in baselines:
            target = main[m][1].total.keys_out
            rows.append(
                _row(m, "bridge", 1.0, *bridge_at_keys(take, database, target, params), take, library, name)
            )
    blender = [b for b in baselines if b in ("decimate", "cartoon")]
    requests: list[tuple[str, str, float, Params]] = []  # (group, method, multiplier, params)
    for m in main:
        counts = {n: f.keys_out for n, f in main[m][1].channels.items()}
        requests += [(m, b, 1.0, Params(keys=counts)) for b in blender]
    if main and sweep:
        first = next(iter(main))
        base = {n: f.keys_out for n, f in main[first][1].channels.items()}
        for mult in sweep:
            counts = {n: min(len(take.curves[n]), max(2, round(k * mult))) for n, k in base.items()}
            requests += [("sweep", b, mult, Params(keys=counts)) for b in blender]
    if requests:
        outs = _baselines(take, [(b, p) for _, b, _, p in requests], name)
        rows += [
            _row(g, b, mult, *o, take, library, name)
            for (g, b, mult, _), o in zip(requests, outs, strict=True)
        ]
    for mult in sweep:
        for m, params in matcher_params.items():
            thr = params.get("threshold") or DEFAULT_THRESHOLD[m]
            out = stylize(take, database, m, **{**params, "threshold": thr * mult})
            rows.append(_row("sweep", m, mult, *out, take, library, name))
        if "bridge" in baselines:
            d = Params()
            gap = d.gap_tolerance or 0.06
            hold = None if d.hold_tolerance is None else d.hold_tolerance * mult  # as bridge_at_keys
            out = stylize(take, database, "bridge", gap_tolerance=gap * mult, hold_tolerance=hold)
            rows.append(_row("sweep", "bridge", mult, *out, take, library, name))
    return rows
