"""Stage 4, analysis: Tables 1 and 2, the rating bar charts, Figure 3.

Calls the analysis package on the study's responses and the stylize reports:

- ``unrefined/``: Table 1 (md/csv/tex), the ANOVA and post hoc JSON per question,
  ``table1_summary.json`` (sphericity, dropped participants, the rows);
- ``refined/``: the same for Table 2 (experiment-1 ratings of the experiment-2
  participants joined with their refined ratings: 7 animation types);
- ``figures/unrefined/``, ``figures/refined/``: bar charts per question (Figures 4-5);
- ``figure3.png``: keyframes per method with the reduction against mocap.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from protocol.runner import RunContext, stage_output_hash

EXPERIMENTS: tuple[str, ...] = ("unrefined", "refined")


def analysis_inputs(ctx: RunContext) -> dict[str, Any]:
    return {
        "study": stage_output_hash(ctx, "study"),
        "stylize": stage_output_hash(ctx, "stylize"),
        "analysis": ctx.config.analysis.model_dump(mode="json"),
    }


def run_analysis(ctx: RunContext, work: Path) -> None:
    from analysis.figures import keyframe_figure, rating_figures
    from analysis.tables import make_tables

    c = ctx.config.analysis
    responses = ctx.stage_dir("study") / "responses"
    for exp in EXPERIMENTS:
        out = work / exp
        out.mkdir()
        make_tables(responses, exp, out, corrected=c.corrected, alpha=c.alpha)
        fig_dir = work / "figures" / exp
        fig_dir.mkdir(parents=True)
        rating_figures(responses, exp, fig_dir)
    reports = sorted((ctx.stage_dir("stylize") / "reports").glob("*.json"))
    keyframe_figure(reports, work / "figure3.png")
