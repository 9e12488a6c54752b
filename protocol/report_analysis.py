"""The report's analysis sections: Tables 1-2, Figures 4-5, sphericity, dropped participants.

Reads what the analysis stage wrote (``OUT/analysis/<experiment>/``: the
table files and ``summary.json``, the value ``analysis.tables.make_tables``
returned; ``OUT/analysis/figures/<experiment>/*.png``).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from protocol.report_html import Section
from protocol.runner import RunContext

TABLES = {"unrefined": ("Table 1", "Main results of experiment 1, unrefined."),
          "refined": ("Table 2", "Main results of experiment 2, refined.")}  # fmt: skip


def _csv_rows(path: Path) -> list[list[str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return [row for row in csv.reader(fh)]


def _summary(folder: Path) -> dict[str, Any]:
    p = folder / "summary.json"
    return json.loads(p.read_text(encoding="utf-8")) if p.is_file() else {}


def _table_section(ctx: RunContext, exp: str) -> Section:
    label, caption = TABLES[exp]
    folder = ctx.stage_dir("analysis") / exp
    s = Section(f"{label}: {caption.split(',')[0].removeprefix('Main results of ')}", f"table-{exp}")
    s.p(f"{label}. {caption} (as the paper prints it: Variable, Effect, F-test, post hoc analysis)")
    tables = sorted(folder.glob("table*.csv"))
    if tables:
        s.table(_csv_rows(tables[0]))
    else:
        s.note(f"The analysis wrote no {label} for this run.")
    return s


def _figures_section(ctx: RunContext) -> Section:
    s = Section("Figures 4-5: ratings", "ratings")
    s.p("Mean rating per animation type and emotion with standard error bars, per question.")
    for exp in ("unrefined", "refined"):
        for png in sorted((ctx.stage_dir("analysis") / "figures" / exp).glob("*.png")):
            s.img(png, f"Experiment {'1 (unrefined)' if exp == 'unrefined' else '2 (refined)'}: {png.stem}")
    return s


def _sphericity_section(ctx: RunContext) -> Section:
    s = Section("Sphericity and Greenhouse-Geisser", "sphericity")
    s.p(
        "Mauchly's test for every within-subject effect with more than two levels, the Greenhouse-Geisser "
        "epsilon, and whether the GG-corrected p value changes the effect's significance at the "
        "table's alpha."
    )
    for exp in ("unrefined", "refined"):
        rows = _summary(ctx.stage_dir("analysis") / exp).get("sphericity")
        if rows:
            head = list(rows[0])
            s.p(f"Experiment {'1' if exp == 'unrefined' else '2'}:")
            s.table([head, *[[_fmt(r.get(h)) for h in head] for r in rows]])
    return s


def _dropped_section(ctx: RunContext) -> Section:
    s = Section("Participants", "participants")
    for exp in ("unrefined", "refined"):
        summ = _summary(ctx.stage_dir("analysis") / exp)
        dropped = summ.get("dropped") or []
        n = summ.get("participants")
        head = f"Experiment {'1' if exp == 'unrefined' else '2'}: "
        if n is not None:
            head += f"{n} participants analysed. "
        if dropped:
            s.p(head + "Dropped:")
            s.ul([_fmt_dropped(d) for d in dropped])
        else:
            s.p(head + "No participant was dropped.")
    return s


def _fmt_dropped(d: Any) -> str:
    if isinstance(d, dict):
        who = d.get("participant", "?")
        why = d.get("reason", "")
        return f"{who}: {why}"
    return str(d)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "" if v is None else str(v)


def analysis_sections(ctx: RunContext) -> list[Section]:
    return [
        _table_section(ctx, "unrefined"),
        _table_section(ctx, "refined"),
        _figures_section(ctx),
        _sphericity_section(ctx),
        _dropped_section(ctx),
    ]
