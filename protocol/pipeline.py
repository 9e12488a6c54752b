"""The protocol's stages in order, and the checks made before any of them runs."""

from __future__ import annotations

from protocol.analysis_stage import analysis_inputs, run_analysis
from protocol.render_stage import render_inputs, run_render
from protocol.report import report_inputs, run_report
from protocol.runner import RunContext, Stage
from protocol.study_stage import run_study, study_inputs
from protocol.stylize_stage import preflight as stylize_preflight
from protocol.stylize_stage import run_stylize, stylize_inputs

STAGE_NAMES: tuple[str, ...] = ("stylize", "render", "study", "analysis", "report")
# the code each stage runs: a change in it reruns the stage (and, through its outputs, what follows)
STYLIZE_CODE = ("stylize", "data_schema", "protocol.stylize_stage", "protocol.takes", "protocol.polish",
                "protocol.executor")  # fmt: skip
STUDY_CODE = ("study", "data_schema", "protocol.study_stage", "protocol.config", "protocol.tomlwrite")
REPORT_CODE = ("protocol.report", "protocol.report_html", "protocol.report_analysis", "protocol.config")


def stages() -> list[Stage]:
    """stylize -> render -> study -> analysis -> report."""
    return [
        Stage("stylize", run_stylize, stylize_inputs, STYLIZE_CODE),
        Stage(
            "render",
            run_render,
            render_inputs,
            ("render", "data_schema", "protocol.render_stage", "protocol.audio"),
        ),
        Stage("study", run_study, study_inputs, STUDY_CODE, resumable=True),
        Stage(
            "analysis", run_analysis, analysis_inputs, ("analysis", "data_schema", "protocol.analysis_stage")
        ),
        Stage("report", run_report, report_inputs, REPORT_CODE),
    ]


def preflight(ctx: RunContext) -> None:
    """Every check that needs no work: files exist, channels match, audio files are there."""
    from stylize.errors import ToonfaceError

    stylize_preflight(ctx)
    rig = ctx.config.render.rig
    if rig != "toonface-head" and not ctx.resolve(rig).is_file():
        raise ToonfaceError(f"[render] rig: {rig} not found", path=ctx.config_path)
    a = ctx.config.audio
    if a.source == "files":
        for emo in ctx.config.study.emotions:
            if emo not in a.files:
                raise ToonfaceError(f"[audio] files: no WAV for emotion {emo!r}", path=ctx.config_path)
            if not ctx.resolve(a.files[emo]).is_file():
                raise ToonfaceError(f"[audio] files: {a.files[emo]} not found", path=ctx.config_path)
