"""Simulated participants: many sessions of the real experiment, a few through the real window.

``window_participants`` of each experiment's simulated participants
(``[simulation] window_participants``; default one per group, so every run
proves the experiment end to end) run as ``python -m study run --simulate``
children: the same window, player and response store as a real
participant's, with the keys pressed by
:class:`study.responders.SimulatedParticipant`.  The others run the same
trial loop with the same schedule, store and fsync, headless
(:mod:`study.headless`), in this process, in milliseconds each; their answers
are the ones the window would have recorded (the model observer decides,
:mod:`study.observer`, from the clips' properties: ``properties.json``
beside the clip manifest, or ``--properties``).  The protocol, the clips and
their properties are checked once, here, before any session starts (each
child skips decoding the clips again).  Without a display, one Xvfb server
is started for the window children (``Xvfb -displayfd``: it picks a free
display itself, so parallel sessions cannot race for one as ``xvfb-run -a``
can) and stopped at the end; with no window participants none is needed.

Experiment 1: participants ``<prefix>01 ..``, ``female`` of them female
(chosen by the seed), ages uniform in ``age_range``, groups alternating 1, 2
(counterbalanced).  Experiment 2 (refined): ``participants`` people drawn
(by the seed) from the complete experiment-1 sessions in ``out``, ``female``
of them female, or the ones listed; they keep their id, sex, age and group,
and their session is number 2.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from common.atomic import check_output_folder, output_folder
from common.errors import ToonfaceError
from data_schema.responses import read_responses
from data_schema.study import StudyProtocol
from study.config import load_rating_model
from study.design import Experiment, Schedule, check_participant_id, expected_answers, participant_rng
from study.headless import run_headless_session
from study.observer import Observer, load_observer
from study.responders import SimulatedParticipant
from study.session_setup import StudyInputs, default_session, load_inputs, open_store, plan_session
from study.store import response_path

XVFB_SCREEN = "1024x768x24"


@contextlib.contextmanager
def virtual_display() -> Iterator[dict[str, str]]:
    """The environment for child sessions: as it is with a display, else with a private Xvfb."""
    env = dict(os.environ)
    if env.get("DISPLAY"):
        yield env
        return
    if not shutil.which("Xvfb"):
        raise ToonfaceError("no display and no Xvfb: simulated sessions need one (apt-get install xvfb)")
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", "1", "-screen", "0", XVFB_SCREEN, "-nolisten", "tcp"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        number = server.stdout.readline().strip()
        if not number.isdigit():
            raise ToonfaceError("Xvfb did not start (no display number)")
        env["DISPLAY"] = f":{number}"
        yield env
    finally:
        server.terminate()
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()


@dataclass(frozen=True)
class SimulatedPerson:
    participant: str
    sex: str
    age: int
    group: int


def check_model_covers(observer: Observer, schedule: Schedule, source: Path | None = None) -> None:
    """Every clip the schedule shows has the properties the observer weighs (one-line error otherwise)."""
    observer.check_covers([t.clip_id for t in schedule.trials], source)


def default_properties(clips: str | Path) -> Path:
    """Where the clips' properties are looked for: ``properties.json`` beside the clip manifest."""
    return Path(clips).parent / "properties.json"


def experiment1_people(
    protocol: StudyProtocol, participants: int, female: int, prefix: str
) -> list[SimulatedPerson]:
    """Ids, sexes, ages and groups of simulated experiment-1 participants (from the study seed)."""
    if not 0 <= female <= participants:
        raise ToonfaceError(f"female = {female} must be between 0 and participants = {participants}")
    check_participant_id(f"{prefix}01")
    config, sim = protocol.study, protocol.simulation
    rng = participant_rng(config.resolved_seed(), "unrefined", prefix, "demographics")
    women = set(rng.sample(range(participants), female))
    width = max(2, len(str(participants)))
    groups = len(config.emotion_order)
    return [
        SimulatedPerson(
            participant=f"{prefix}{i + 1:0{width}d}",
            sex="female" if i in women else "male",
            age=rng.randint(*sim.age_range),
            group=1 + i % groups,
        )
        for i in range(participants)
    ]


def _complete_experiment1(protocol: StudyProtocol, out: Path) -> dict[str, SimulatedPerson]:
    config = protocol.study
    want = expected_answers(config, "unrefined")
    people = {}
    for path in sorted((out / "data").glob(f"study-{config.name}_subject-*_session-1_data.csv")):
        df = read_responses(path)
        if len(df) != want or set(df["experiment"]) != {"unrefined"}:
            continue
        row = df.iloc[0]
        people[str(row.participant)] = SimulatedPerson(
            str(row.participant), str(row.sex), int(row.age), int(row.group)
        )
    return people


def experiment2_people(
    protocol: StudyProtocol,
    out: Path,
    participants: int | None,
    female: int | None,
    listed: list[str] | None = None,
) -> list[SimulatedPerson]:
    """Experiment-2 participants drawn from the complete experiment-1 sessions in ``out``."""
    pool = _complete_experiment1(protocol, out)
    if not pool:
        raise ToonfaceError(
            "no complete experiment-1 session to draw refined participants from", path=out / "data"
        )
    if listed:
        missing = [p for p in listed if p not in pool]
        if missing:
            raise ToonfaceError(
                f"participant {missing[0]!r} has no complete experiment-1 session", path=out / "data"
            )
        return [pool[p] for p in listed]
    sim = protocol.simulation
    n = sim.refined_participants if participants is None else participants
    f = sim.refined_female if female is None else female
    women = sorted(p for p, s in pool.items() if s.sex == "female")
    others = sorted(p for p, s in pool.items() if s.sex != "female")
    if f > len(women) or n - f > len(others) or f > n:
        raise ToonfaceError(
            f"cannot draw {n} refined participants with {f} female from {len(women)} female and "
            f"{len(others)} other complete experiment-1 sessions",
            path=out / "data",
        )
    rng = participant_rng(protocol.study.resolved_seed(), "refined", "pool", "demographics")
    chosen = sorted(rng.sample(women, f) + rng.sample(others, n - f))
    return [pool[p] for p in chosen]


def window_people(people: list[SimulatedPerson], n: int | None) -> set[str]:
    """Who goes through the real window: ``n`` people taken group by group (None: one per group).

    The first person of each group, then the second of each, ...; so any
    ``n`` at least the number of groups covers every group.
    """
    groups: dict[int, list[SimulatedPerson]] = {}
    for p in people:
        groups.setdefault(p.group, []).append(p)
    if n is None:
        n = len(groups)
    order = [
        g[i] for i in range(max(map(len, groups.values()), default=0)) for g in groups.values() if i < len(g)
    ]
    return {p.participant for p in order[:n]}


def _child_command(
    protocol: Path,
    clips: Path,
    out: Path,
    person: SimulatedPerson,
    experiment: Experiment,
    model: Path | None,
    resume: bool,
    window_size: tuple[int, int],
    properties: Path | None = None,
) -> list[str]:
    cmd = [sys.executable, "-m", "study", "run", "--simulate", "--skip-clip-decode"]
    cmd += ["--protocol", str(protocol), "--clips", str(clips)]
    cmd += ["--participant", person.participant, "--sex", person.sex, "--age", str(person.age)]
    cmd += ["--group", str(person.group), "--experiment", experiment, "--out", str(out)]
    cmd += ["--window-size", f"{window_size[0]}x{window_size[1]}"]
    if experiment == "refined":
        cmd += ["--exp1-participant", person.participant]
    if model is not None:
        cmd += ["--model", str(model)]
    if properties is not None:
        cmd += ["--properties", str(properties)]
    if resume:
        cmd += ["--resume"]
    return cmd


def _headless(
    inputs: StudyInputs, out: Path, person: SimulatedPerson, observer: Observer, resume: bool
) -> None:
    """One simulated session without a window, in this process (``study run --simulate --headless``)."""
    prepared = plan_session(
        inputs,
        out,
        person.participant,
        person.sex,
        person.age,
        group=person.group,
        exp1_participant=person.participant,
        session=default_session(inputs.experiment),
        resume=resume,
    )
    if prepared.complete:
        return
    check_model_covers(observer, prepared.schedule)
    store = open_store(prepared, out, resume)
    responder = SimulatedParticipant(observer, prepared.schedule.seed, prepared.info)
    run_headless_session(inputs.config, prepared.schedule, prepared.info, store, responder)


def simulate_participants(
    protocol: str | Path,
    clips: str | Path,
    out: str | Path,
    *,
    participants: int | None = None,
    female: int | None = None,
    model: str | Path | None = None,
    properties: str | Path | None = None,
    jobs: int = 2,
    experiment: Experiment = "unrefined",
    resume: bool = False,
    from_participants: list[str] | None = None,
    prefix: str = "S",
    window_size: tuple[int, int] = (320, 240),
    window_participants: int | None = None,
) -> list[Path]:
    """Run simulated sessions of the real experiment; return their response CSVs.

    Parameters
    ----------
    protocol, clips, out
        Protocol TOML, clip manifest, psych-DS dataset folder (created; removed
        again if nothing was written into it).
    participants, female
        How many, and how many female (default: the ``[simulation]`` table).
    model
        Rating model TOML (default: the protocol's ``[simulation.model]``).
    properties
        The clips' properties (default: ``properties.json`` beside the clip manifest);
        a model observer that weighs properties refuses to start without them.
    jobs
        Window sessions run in parallel processes (the headless ones run beside them).
    experiment
        ``"unrefined"`` (experiment 1) or ``"refined"`` (drawn from experiment 1 in ``out``).
    resume
        Resume interrupted sessions; complete ones are left as they are.  Without it an
        existing session is an error (nothing is overwritten).
    from_participants
        Refined: the experiment-1 ids to run, instead of drawing them.
    window_participants
        How many go through the real window (default: ``[simulation] window_participants``,
        whose default is one per group).
    """
    protocol, clips, out = Path(protocol), Path(clips), Path(out)
    if jobs < 1:
        raise ToonfaceError(f"-j must be at least 1, not {jobs}")
    if window_participants is not None and window_participants < 0:
        raise ToonfaceError(f"--window-participants must be at least 0, not {window_participants}")
    inputs = load_inputs(protocol, clips, experiment)  # clips decoded once, for every session
    spec = inputs.protocol
    rating_model = load_rating_model(model) if model is not None else spec.simulation.model
    props_path = Path(properties) if properties is not None else default_properties(clips)
    observer = load_observer(rating_model, props_path)
    observer.check_covers([clip.clip_id for clip, _ in inputs.clips.values()], props_path)
    check_output_folder(out)
    if experiment == "unrefined":
        sim = spec.simulation
        people = experiment1_people(
            spec,
            sim.participants if participants is None else participants,
            sim.female if female is None else female,
            prefix,
        )
    else:
        people = experiment2_people(spec, out, participants, female, from_participants)
    session = default_session(experiment)
    paths = [response_path(out, spec.study.name, p.participant, session) for p in people]
    if not resume:
        taken = [p for p in paths if p.exists() and _rows(p) > 0]
        if taken:
            raise ToonfaceError("session already exists (use --resume to continue)", path=taken[0])
    want = expected_answers(spec.study, experiment)
    n_window = spec.simulation.window_participants if window_participants is None else window_participants
    windowed = window_people(people, n_window)
    todo = [
        (p, path)
        for p, path in zip(people, paths, strict=True)
        if not (resume and path.exists() and _rows(path) >= want)
    ]

    def done(person: SimulatedPerson, path: Path, how: str) -> None:
        print(
            f"toonface study simulate: {person.participant} done ({_rows(path)}/{want} answers, {how})",
            file=sys.stderr,
            flush=True,
        )

    def in_window(person: SimulatedPerson, path: Path, env: dict[str, str]) -> str | None:
        cmd = _child_command(
            protocol,
            clips,
            out,
            person,
            experiment,
            model and Path(model),
            resume,
            window_size,
            props_path if rating_model.properties_used() else None,
        )
        proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
        if proc.returncode != 0:
            lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
            err = [ln for ln in lines if "error" in ln.lower()] or lines
            return f"participant {person.participant}: {err[-1] if err else f'exit {proc.returncode}'}"
        done(person, path, "window")
        return None

    def headless_all(items: list[tuple[SimulatedPerson, Path]]) -> list[str]:
        failures = []
        for person, path in items:
            try:
                _headless(inputs, out, person, observer, resume)
            except ToonfaceError as exc:
                failures.append(f"participant {person.participant}: {exc}")
                continue
            done(person, path, "headless")
        return failures

    window_items = [(p, path) for p, path in todo if p.participant in windowed]
    headless_items = [(p, path) for p, path in todo if p.participant not in windowed]
    print(  # the run's first line: what runs, and the -j chosen
        f"toonface study simulate: {len(todo)} participant(s) of {len(people)} to run, "
        f"{len(window_items)} in the PsychoPy window and {len(headless_items)} headless, -j {jobs}",
        file=sys.stderr,
        flush=True,
    )
    with output_folder(out) as folder:
        try:
            display = virtual_display() if window_items else contextlib.nullcontext(dict(os.environ))
            with display as env, ThreadPoolExecutor(1) as side, ThreadPoolExecutor(jobs) as pool:
                headless = side.submit(headless_all, headless_items)  # beside the window children
                windows = [pool.submit(in_window, p, path, env) for p, path in window_items]
                failures = [f for f in (w.result() for w in windows) if f] + headless.result()
        finally:
            if any(p.exists() for p in paths):
                folder.keep()  # sessions that ran stay, to be resumed
        if failures:
            raise ToonfaceError(f"{len(failures)} simulated session(s) failed; first: {failures[0]}")
    return paths


def _rows(path: Path) -> int:
    with path.open("rb") as fh:
        return max(0, sum(1 for line in fh if line.endswith(b"\n")) - 1)
