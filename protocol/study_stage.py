"""Stage 3, study: the rating experiment with simulated participants, both experiments.

Runs ``toonface study simulate`` (the real PsychoPy experiment with emulated
key presses, in a child process: psychopy stays out of this one) for
experiment 1 (unrefined; the paper: 18 participants, 7 female) and then
experiment 2 (refined; 14 of them, 6 female), into one psych-DS dataset
``OUT/study/responses/``.  The config the study reads is
``OUT/study/protocol.toml``, the resolved config of this run.  Without a
display (no ``DISPLAY``) the study runs its sessions under ``xvfb-run``.
The study stage resumes: an interrupted stage keeps its finished sessions
(``OUT/.study.partial/``, while its inputs are unchanged) and ``study
simulate --resume`` completes the rest.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

from common.errors import ToonfaceError
from protocol.config import write_effective_config
from protocol.runner import RunContext, stage_output_hash


def study_inputs(ctx: RunContext) -> dict[str, Any]:
    c = ctx.config
    return {
        "render": stage_output_hash(ctx, "render"),
        "seed": c.seed,
        "study": c.study.model_dump(mode="json"),
        "simulation": c.simulation.model_dump(mode="json"),
    }


def simulate(ctx: RunContext, work: Path, experiment: str, participants: int, female: int) -> None:
    """One ``study simulate`` run in a child process; its one-line error becomes ours."""
    cmd = [
        sys.executable,
        "-m",
        "study",
        "simulate",
        "--protocol",
        str(work / "protocol.toml"),
        "--clips",
        str(ctx.stage_dir("render") / "clips" / "manifest.json"),
        "--participants",
        str(participants),
        "--female",
        str(female),
        "--out",
        str(work / "responses"),
        "-j",
        str(ctx.jobs),
        "--experiment",
        experiment,
        "--resume",
    ]
    ctx.log(f"protocol: study: experiment {experiment}: {participants} simulated participants ({female} f)")
    proc = subprocess.run(
        cmd, stdout=subprocess.PIPE, stderr=None if ctx.progress else subprocess.PIPE, text=True
    )
    if proc.returncode != 0:
        tail = (proc.stderr or "").strip().splitlines()[-1:] if proc.stderr else []
        raise ToonfaceError(
            f"study simulate --experiment {experiment} failed (exit {proc.returncode})"
            + (f": {tail[0]}" if tail else "")
        )
    with open(work / f"simulate-{experiment}.log", "w", encoding="utf-8") as fh:
        fh.write(proc.stdout)


def run_study(ctx: RunContext, work: Path) -> None:
    c = ctx.config
    write_effective_config(c, ctx.base, work / "protocol.toml")
    sim = c.simulation
    simulate(ctx, work, "unrefined", sim.participants, sim.female)
    simulate(ctx, work, "refined", sim.refined_participants, sim.refined_female)
