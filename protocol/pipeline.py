"""The protocol's stages in order, and the checks made before any of them runs."""

from __future__ import annotations

from protocol.analysis_stage import analysis_inputs, run_analysis
from protocol.render_stage import render_inputs, run_render
from protocol.report import report_inputs, run_report
from protocol.runner import RunContext, Stage, is_current
from protocol.study_stage import run_study, study_inputs
from protocol.stylize_stage import preflight as stylize_preflight
from protocol.stylize_stage import run_stylize, stylize_inputs

STAGE_NAMES: tuple[str, ...] = ("stylize", "render", "study", "analysis", "report")


def stages() -> list[Stage]:
    """stylize -> render -> study -> analysis -> report (code identities: :mod:`protocol.codehash`)."""
    return [
        Stage("stylize", run_stylize, stylize_inputs),
        Stage("render", run_render, render_inputs),
        Stage("study", run_study, study_inputs, resumable=True),
        Stage("analysis", run_analysis, analysis_inputs),
        Stage("report", run_report, report_inputs),
    ]


def preflight(ctx: RunContext) -> None:
    """Every check that needs no work: files exist, channels match, audio files are there."""
    from common.errors import ToonfaceError

    stylize_preflight(ctx, channels=not is_current(ctx, stages()[0]))  # checked when its inputs were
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
