"""Stage 3, study: the rating experiment with simulated participants, both experiments.

First the clips are measured (:mod:`protocol.clip_properties`): ``OUT/study/properties.json``
holds what the model observers see of each clip (style distance to the
database the matchers searched, RMS to the clip's mocap, jitter, range, L/R
asymmetry, holds, motion energy of the rendered frames).  Then
it runs ``toonface study simulate`` (the real PsychoPy experiment with emulated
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
        # what the clip properties are measured on and against (protocol.clip_properties)
        "channels": c.channels.model_dump(mode="json"),
        "database": c.database.model_dump(mode="json"),
    }


def write_properties(ctx: RunContext, work: Path) -> Path:
    """``work/properties.json``: every clip's properties, measured on its take and its MP4."""
    from common.atomic import atomic_write
    from protocol.clip_properties import measure_clips
    from stylize.database import default_database, excluded, read_database

    c = ctx.config
    files = [str(ctx.resolve(f)) for f in c.database.files]
    faces = tuple(s.face for s in c.artist if s.face is not None)  # held out, as the stylize stage does
    takes = read_database(files, faces).takes if files else excluded(default_database().takes, faces)
    name = (
        ", ".join(Path(f).name for f in files)
        or "the default library (Noto faces) without the artist clips' faces"
    )
    render = ctx.stage_dir("render")
    props = measure_clips(
        render / "stimuli.json", render / "clips" / "manifest.json", c.channels.stylized,
        c.channels.from_mocap, c.channels.unlisted, library=takes, library_name=name,
    )  # fmt: skip
    out = work / "properties.json"
    with atomic_write(out) as fh:
        fh.write(props.to_json())
    ctx.log(f"protocol: study: measured {len(props.clips)} clips for the model observers")
    return out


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
        "--properties",
        str(work / "properties.json"),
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
    write_properties(ctx, work)
    sim = c.simulation
    simulate(ctx, work, "unrefined", sim.participants, sim.female)
    simulate(ctx, work, "refined", sim.refined_participants, sim.refined_female)
