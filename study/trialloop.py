"""The session's trial loop, the same with a window and headless (plain Python, no psychopy).

:func:`run_trials` walks a participant's schedule: instructions (or a
welcome-back screen when resumed), an optional practice trial (not
recorded), then every trial not yet fully answered -- the clip (fixation
cross, then the clip, muted or with sound as its block says), the block's
open questions one at a time -- with a break screen between blocks and a
thank-you screen at the end.  Every answer goes to the response store (one
fsync'ed line) before the next screen; every playback of a clip goes to the
frame log with its playback id.  ESC asks for confirmation (Y quits, N
continues; during a clip, N shows the clip again from the start).

What is on the screen and how keys arrive is the :class:`Presenter`'s job:
:class:`study.experiment.WindowPresenter` (PsychoPy) or
:class:`study.headless.HeadlessPresenter` (a simulated participant, no
window).  ``tests/test_study_session.py`` runs both and checks their rows
against the schedule and the rating model.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from common.errors import ToonfaceError
from data_schema.study import StudyConfig
from study.design import Schedule, Trial
from study.responders import ParticipantInfo
from study.store import ResponseStore
from study.texts import BREAK, INSTRUCTIONS, PRACTICE, RESUME, THANKS

if TYPE_CHECKING:
    import pandas as pd

ProgressCallback = Callable[[int, int], None]


class Quit(Exception):
    """The participant confirmed ESC."""


@dataclass
class PlaybackLog:
    """What one playback put on the screen (flip times in unix seconds)."""

    flips: list[tuple[int, float, int]] = field(
        default_factory=list
    )  # (clip frame, flip time, dropped before it)
    dropped: int = 0
    aborted: bool = False  # escape pressed during the clip


@dataclass
class SessionResult:
    answered: int  # answers given in this run
    on_disk: int  # answers in the file now
    planned: int
    completed: bool
    quit: bool


class Presenter(Protocol):
    """Puts the session's screens up and returns what the participant did."""

    software: str  # the ``software`` column of every row

    def message(self, text: str) -> None:
        """Show ``text`` until SPACE; raise :class:`Quit` if the participant confirms ESC."""

    def prepare(self, trial: Trial) -> None:
        """Load the trial's clip (decode, sound) before it is shown."""

    def prefetch(self, trial: Trial) -> None:
        """Start loading the next trial's clip while questions are answered."""

    def clip(self, trial: Trial) -> PlaybackLog:
        """The fixation cross, then the clip; ``aborted`` if ESC was pressed during it."""

    def confirm_quit(self) -> None:
        """Ask "quit?": raise :class:`Quit` on Y, return on N."""

    def rating(self, trial: Trial | None, question: str) -> tuple[int, float, float]:
        """Ask one question (``trial`` None: practice); (rating 1-7, onset, key time), unix seconds."""


def check_resume(
    existing: pd.DataFrame, schedule: Schedule, info: ParticipantInfo, path: str | Path | None = None
) -> int:
    """Check the rows already on disk are this schedule's first answers; return how many.

    Raises ToonfaceError naming the first row that differs (another protocol,
    seed or group).  ``tests/test_study_resume.py`` checks it.
    """
    planned = schedule.answers
    if len(existing) > len(planned):
        raise ToonfaceError(
            f"cannot resume: {len(existing)} answers on disk, the schedule has {len(planned)}", path=path
        )
    by_trial = {t.trial: t for t in schedule.trials}
    for i, row in enumerate(existing.itertuples(index=False)):
        trial, question = planned[i]
        t = by_trial[trial]
        if (int(row.trial), row.question, row.clip_id) != (trial, question, t.clip_id):
            raise ToonfaceError(
                f"cannot resume: line {i + 2} is trial {row.trial} {row.question} of {row.clip_id}, "
                f"the schedule asks trial {trial} {question} of {t.clip_id} "
                "(different protocol, seed or group?)",
                path=path,
            )
        if str(row.participant) != info.participant or int(row.group) != info.group:
            raise ToonfaceError(
                f"cannot resume: line {i + 2} is participant {row.participant} group {row.group}, "
                f"not {info.participant} group {info.group}",
                path=path,
            )
    return len(existing)


def answer_row(
    info: ParticipantInfo,
    trial: Trial,
    question: str,
    rating: int,
    onset: float,
    t: float,
    dropped: int,
    software: str,
) -> dict:
    """One response row (every column of :data:`data_schema.responses.RESPONSE_COLUMNS`)."""
    return {
        "participant": info.participant,
        "sex": info.sex,
        "age": info.age,
        "group": info.group,
        "experiment": info.experiment,
        "exp1_participant": info.exp1_participant,
        "block": trial.block,
        "trial": trial.trial,
        "repetition": trial.repetition,
        "clip_id": trial.clip_id,
        "condition": trial.condition,
        "emotion": trial.emotion,
        "example": trial.example,
        "question": question,
        "rating": rating,
        "rt": round(max(0.0, t - onset), 6),
        "onset": round(onset, 6),
        "response_time": round(t, 6),
        "dropped_frames": dropped,
        "software": software,
    }


def run_trials(
    config: StudyConfig,
    schedule: Schedule,
    info: ParticipantInfo,
    store: ResponseStore,
    ui: Presenter,
    progress: ProgressCallback | None = None,
) -> SessionResult:
    """Run the session from its first unanswered question; every answer is on disk before the next screen.

    The answers already in ``store`` must be the schedule's first ones
    (:func:`check_resume`; the session setup checked that before anything
    was shown).
    """
    done = check_resume(store.existing, schedule, info, store.path)
    planned = schedule.answers
    answered_before = set(planned[:done])
    quit_ = False

    def one_trial(trial: Trial, asked: set[str], record: bool, upcoming: Trial | None = None) -> None:
        ui.prepare(trial)
        while True:
            log = ui.clip(trial)
            if record:
                store.append_frames(trial.trial, trial.clip_id, log.flips)
            if not log.aborted:
                break
            ui.confirm_quit()  # raises Quit on Y; on N the clip starts over
        if upcoming is not None:
            ui.prefetch(upcoming)
        for q in trial.questions:
            if q in asked:
                continue
            rating, onset, t = ui.rating(trial if record else None, q)
            if not record:
                continue
            store.append_answer(answer_row(info, trial, q, rating, onset, t, log.dropped, ui.software))
            if progress is not None:
                progress(store.on_disk, len(planned))

    try:
        if done == 0:
            ui.message(INSTRUCTIONS)
            if config.practice_trial:
                ui.message(PRACTICE)
                first = [t for t in schedule.trials if t.block == 1]
                rng = random.Random(f"toonface:practice:{schedule.seed}:{info.participant}")
                one_trial(rng.choice(first), set(), record=False)
        elif done < len(planned):
            ui.message(RESUME)
        previous_block = None
        trials = schedule.trials
        for i, trial in enumerate(trials):
            asked = {q for q in trial.questions if (trial.trial, q) in answered_before}
            if len(asked) == len(trial.questions):
                previous_block = trial.block
                continue
            if previous_block is not None and trial.block != previous_block and config.break_between_blocks:
                sound = " (with sound)" if trial.audio else " (without sound)"
                ui.message(BREAK.format(block=trial.block, blocks=config.n_blocks, sound=sound))
            previous_block = trial.block
            one_trial(trial, asked, record=True, upcoming=trials[i + 1] if i + 1 < len(trials) else None)
        ui.message(THANKS)
    except Quit:
        quit_ = True
    return SessionResult(
        answered=store.on_disk - done,
        on_disk=store.on_disk,
        planned=len(planned),
        completed=store.on_disk == len(planned),
        quit=quit_,
    )
