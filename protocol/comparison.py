"""The stylize stage's comparison: every matcher beside bridge, Decimate and the Cartoon filter.

For every mocap take, one job on the run's executor (:func:`comparison_job`)
runs :func:`stylize.compare.compare_take` on the take's stylized channels
(with the matchers' own results handed in, so they are not computed twice)
and measures every output against the take and the library
(``[comparison] library``, default the database).  :func:`write_comparison`
writes ``comparison.json`` (every row, the library named) and
``comparison.png`` (style distance against RMS: each method's points along
its sweep, the equal-key points marked).  The report reads both
(:func:`summary_rows`, :func:`verdicts`).  ``tests/test_protocol_e2e.py``
checks the files of a quick run.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from curves.model import Take
from data_schema.report import Report
from stylize.style import StyleFeatures, style_features

__all__ = ["comparison_job", "summary_rows", "verdicts", "write_comparison"]

SCHEMA = "toonface.protocol.comparison/1"
MEASURES = ("keys", "rms", "max_dev", "style_distance", "coverage", "lr_asymmetry", "jitter")


def library_features(files: Sequence[str], db_files: Sequence[str]) -> StyleFeatures:
    """The style features of the library the outputs are measured against.

    ``[comparison] library`` files, else the whole database (its files, or the
    packaged default with no face held out).  Read on the driver: the jobs
    carry the features, so workers need none of the files.
    """
    from protocol.stylize_stage import load_database
    from stylize.database import read_database

    return style_features((read_database(tuple(files)) if files else load_database(tuple(db_files))).takes)


def comparison_job(job: tuple[Any, ...]) -> list[dict[str, Any]]:
    """One take's rows; ``job`` is (take, database source, library features, params, baselines, sweep,
    mains, name), the database source as :func:`protocol.stylize_stage.database_source` gives it."""
    from protocol.stylize_stage import job_database
    from stylize.compare import compare_take

    take, db, library, params, baselines, sweep, mains, name = job
    mains = {m: (t, Report.model_validate(r)) for m, (t, r) in mains.items()}
    rows = compare_take(
        take,
        job_database(db),
        library,
        params,
        baselines=baselines,
        sweep=sweep,
        mains=mains,
        name=name,
    )
    return [dict(r, take=name) for r in rows]


def _mean(rows: Sequence[dict[str, Any]], key: str) -> float | None:
    vals = [r[key] for r in rows if r[key] is not None]
    return sum(vals) / len(vals) if vals else None


def summary_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The equal-key rows averaged over takes: one per (matcher group, method), groups in order."""
    out = []
    groups = list(dict.fromkeys(r["group"] for r in rows if r["group"] != "sweep"))
    for g in groups:
        for method in dict.fromkeys(r["method"] for r in rows if r["group"] == g):
            sel = [r for r in rows if r["group"] == g and r["method"] == method]
            out.append(
                {"group": g, "method": method, "takes": len(sel), **{k: _mean(sel, k) for k in MEASURES}}
            )
    return out


def _apart(a: float, b: float) -> tuple[str, str]:
    """``a`` and ``b`` with three decimals, or as many more (up to five) as it takes to tell them apart."""
    for d in (3, 4, 5):
        if f"{a:.{d}f}" != f"{b:.{d}f}":
            break
    return f"{a:.{d}f}", f"{b:.{d}f}"


def verdicts(summary: Sequence[dict[str, Any]]) -> list[str]:
    """One sentence per matcher: which output is closest to the library at its key count, at what RMS.

    Two distances that round alike are printed with the decimals that tell them apart
    (``tests/test_protocol_comparison.py``)."""
    out = []
    for g in dict.fromkeys(r["group"] for r in summary):
        sel = [r for r in summary if r["group"] == g]
        best = min(sel, key=lambda r: r["style_distance"])
        mine = next(r for r in sel if r["method"] == g)
        dec = next((r for r in sel if r["method"] == "decimate"), None)
        if best is mine:
            cost = f"; its RMS is {mine['rms'] / dec['rms']:.1f}x Decimate's" if dec and dec["rms"] else ""
            others = min((r for r in sel if r is not mine), key=lambda r: r["style_distance"], default=None)
            near = others["style_distance"] if others else mine["style_distance"]
            m, o = _apart(mine["style_distance"], near)
            beside = f", ahead of {others['method']} ({o})" if others else ""
            out.append(
                f"At {g}'s key count ({mine['keys']:.0f} keys a take), {g} itself is closest to the library "
                f"(style distance {m}{beside}){cost}."
            )
        else:
            b, m = _apart(best["style_distance"], mine["style_distance"])
            out.append(
                f"At {g}'s key count ({mine['keys']:.0f} keys a take), {best['method']} is closer to the "
                f"library than {g} (style distance {b} against {m}), at RMS {best['rms']:.4f} against "
                f"{g}'s {mine['rms']:.4f}."
            )
    return out


def _plot(rows: Sequence[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from common.atomic import atomic_path

    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=110)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    colours = dict(zip(methods, plt.get_cmap("tab10").colors, strict=False))
    first = next((r["group"] for r in rows if r["group"] != "sweep"), None)
    for m in methods:
        # a method's knob: its sweep, and its run at the first matcher's key count (or its own default)
        pts: dict[float, list[dict[str, Any]]] = {}
        for r in rows:
            if r["method"] != m:
                continue
            if r["group"] == "sweep":
                pts.setdefault(r["multiplier"], []).append(r)
            elif r["group"] == m or (r["group"] == first and m not in {x["group"] for x in rows}):
                pts.setdefault(1.0, []).append(r)
        line = sorted((_mean(v, "rms") or 0.0, _mean(v, "style_distance") or 0.0) for v in pts.values())
        ax.plot([x[0] for x in line], [x[1] for x in line], "-o", color=colours[m], label=m, ms=4, lw=1.2)
    for r in rows:  # the equal-key points of each matcher's group, hollow
        if r["group"] != "sweep":
            ax.plot(
                r["rms"], r["style_distance"], "o", mfc="none", color=colours[r["method"]], ms=7, alpha=0.5
            )
    ax.set_xscale("log")
    ax.set_xlabel("RMS deviation from the mocap (channel units, log)")
    ax.set_ylabel("style distance to the library (0 = the library)")
    ax.set_title("Each method along its sweep; hollow: every take at a matcher's key count", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def write_comparison(work: Path, rows: list[dict[str, Any]], library: Sequence[str]) -> dict[str, Any]:
    """``comparison.json`` and ``comparison.png`` under ``work``; returns the JSON document."""
    import json

    from common.atomic import atomic_write

    doc = {"schema": SCHEMA, "library": list(library), "rows": rows, "summary": summary_rows(rows)}
    doc["verdicts"] = verdicts(doc["summary"])
    with atomic_write(work / "comparison.json") as fh:
        json.dump(doc, fh, indent=1, sort_keys=True)
        fh.write("\n")
    if rows:
        _plot(rows, work / "comparison.png")
    return doc


def mains_of(styled: dict[Any, tuple[Take, dict[str, Any]]], emo: str, ex: int, channels: list[str]):
    """The matchers' results of one take, on its stylized channels, as :func:`comparison_job` takes them."""
    return {
        m: (full.subset(channels), rep) for (e, x, m), (full, rep) in styled.items() if (e, x) == (emo, ex)
    }
