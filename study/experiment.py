"""The rating experiment in PsychoPy: one window, one session, every answer saved at once.

A session is: instructions (or a welcome-back screen when resumed), an
optional practice trial (not recorded), then every trial of the schedule --
fixation cross, the clip (muted or with sound as its block says), the
block's questions one at a time on a 7-point scale answered with the number
keys 1-7 -- with a break screen between blocks and a thank-you screen at the
end.  ESC asks for confirmation (Y quits, N continues); everything answered
so far is already on disk.

Real participants and simulated ones go through the same code: a
:class:`Responder` is told which screen is up and may press a key (the
simulated participant injects it into PsychoPy's key buffer, exactly where a
real key press lands); the session then reads keys from that buffer.  With
``realtime=False`` the session flips without vsync or waits and shows every
``frame_step``-th clip frame.

This module and :mod:`study.player`, :mod:`study.screens`, :mod:`study.responders` are the only
ones that import psychopy.
"""

from __future__ import annotations

import random
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

from psychopy import core, event, logging, visual

from common.errors import ToonfaceError
from data_schema.study import StudyConfig
from study.design import Schedule, Trial
from study.player import FramePlayer, PlaybackLog
from study.responders import ParticipantInfo, Responder, SimulatedParticipant
from study.screens import (
    BREAK,
    CONFIRM_QUIT,
    INSTRUCTIONS,
    PRACTICE,
    RESUME,
    THANKS,
    FixationScreen,
    MessageScreen,
    RatingScreen,
)
from study.store import ResponseStore, software_versions

__all__ = [
    "ParticipantInfo",
    "Responder",
    "Session",
    "SessionResult",
    "SimulatedParticipant",
    "check_resume",
    "open_window",
    "run_session",
]

# the number row and the keypad (pyglet names keypad keys num_1 .. num_7)
RATING_KEYS = [str(i) for i in range(1, 8)] + [f"num_{i}" for i in range(1, 8)]
ProgressCallback = Callable[[int, int], None]


@dataclass
class SessionResult:
    answered: int  # answers given in this run
    on_disk: int  # answers in the file now
    planned: int
    completed: bool
    quit: bool


class _Quit(Exception):
    """The participant confirmed ESC."""


def open_window(
    config: StudyConfig, fullscreen: bool, size: tuple[int, int] | None, realtime: bool
) -> visual.Window:
    """The session's one window (pyglet; fullscreen for participants, windowed for tests)."""
    logging.console.setLevel(logging.ERROR)
    opts = config.player
    return visual.Window(
        size=list(size or opts.window_size),
        fullscr=fullscreen,
        screen=opts.screen,
        color=opts.background,
        units="height",
        winType="pyglet",
        waitBlanking=realtime,
        allowGUI=not fullscreen,
        checkTiming=False,
    )


def check_resume(store: ResponseStore, schedule: Schedule, info: ParticipantInfo) -> int:
    """Check the rows already on disk are this schedule's first answers; return how many."""
    df = store.existing
    planned = schedule.answers
    if len(df) > len(planned):
        raise ToonfaceError(
            f"cannot resume: {len(df)} answers on disk, the schedule has {len(planned)}", path=store.path
        )
    by_trial = {t.trial: t for t in schedule.trials}
    for i, row in enumerate(df.itertuples(index=False)):
        trial, question = planned[i]
        t = by_trial[trial]
        if (int(row.trial), row.question, row.clip_id) != (trial, question, t.clip_id):
            raise ToonfaceError(
                f"cannot resume: row {i + 2} is trial {row.trial} {row.question} of {row.clip_id}, "
                f"the schedule "
                f"asks trial {trial} {question} of {t.clip_id} (different protocol, seed or group?)",
                path=store.path,
            )
        if str(row.participant) != info.participant or int(row.group) != info.group:
            raise ToonfaceError(
                f"cannot resume: row {i + 2} is participant {row.participant} group {row.group}, "
                f"not {info.participant} group {info.group}",
                path=store.path,
            )
    return len(df)


class Session:
    """One participant's session in one window."""

    def __init__(
        self,
        config: StudyConfig,
        schedule: Schedule,
        info: ParticipantInfo,
        store: ResponseStore,
        responder: Responder,
        win: visual.Window,
        realtime: bool = True,
        frame_step: int = 1,
        progress: ProgressCallback | None = None,
    ) -> None:
        self.config, self.schedule, self.info, self.store = config, schedule, info, store
        self.responder, self.win, self.realtime, self.progress = responder, win, realtime, progress
        self.player = FramePlayer(
            win,
            config.player.clip_height,
            realtime=realtime,
            frame_step=frame_step,
            volume=config.player.volume,
        )
        self.fixation = FixationScreen(win)
        self.ratings = {q.id: RatingScreen(win, q) for q in config.questions}
        self.confirm = MessageScreen(win, CONFIRM_QUIT, footer="")
        self.software = software_versions()
        self.unix_offset = time.time() - core.getTime()
        self.on_disk = 0

    # -- waiting for keys -------------------------------------------------------------------------------
    def _wait(
        self, draw, keys: list[str], screen: str, trial: Trial | None = None, question: str | None = None
    ):
        """Show a screen until one of ``keys``; return (key, onset, key time), core clock. ESC: quit?"""
        event.clearEvents("keyboard")
        draw()
        self.win.flip()
        onset = core.getTime()
        self.responder.screen_shown(screen, trial, question)
        while True:
            pressed = event.getKeys(keyList=[*keys, "escape"], timeStamped=True)
            for key, t in pressed:
                if key == "escape":
                    self._confirm_quit()
                    event.clearEvents("keyboard")
                    self.responder.screen_shown(screen, trial, question)
                    break
                return key, onset, t
            draw()
            self.win.flip()

    def _confirm_quit(self) -> None:
        event.clearEvents("keyboard")
        self.confirm.draw()
        self.win.flip()
        self.responder.screen_shown("confirm")
        while True:
            keys = event.getKeys(keyList=["y", "n"])
            if "y" in keys:
                raise _Quit
            if "n" in keys:
                return
            self.confirm.draw()
            self.win.flip()

    def message(self, text: str) -> None:
        screen = MessageScreen(self.win, text)
        self._wait(screen.draw, ["space"], "message")

    # -- one trial --------------------------------------------------------------------------------------
    def _fixate(self) -> None:
        """The fixation cross for ``fixation_duration`` seconds (one flip when simulated).

        Timed by the clock, not by counting refreshes, so it lasts as long
        on a display without vsync (Xvfb) as on a lab monitor.
        """
        self.fixation.draw()
        self.win.flip()
        t0 = core.getTime()
        if not self.realtime:
            return
        period = self.win.monitorFramePeriod or 1 / 60
        while core.getTime() - t0 < self.config.fixation_duration - period / 2:
            self.fixation.draw()
            self.win.flip()

    def _escape_pressed(self) -> bool:
        return bool(event.getKeys(keyList=["escape"]))

    def _show_clip(self, trial: Trial) -> PlaybackLog:
        while True:
            self._fixate()
            self.responder.screen_shown("clip", trial)
            log = self.player.play(
                trial.clip_path, trial.clip, trial.audio, check_escape=self._escape_pressed
            )
            self.win.flip()
            if not log.aborted:
                return log
            self._confirm_quit()  # raises _Quit on Y; on N the clip starts over

    def run_trial(
        self, trial: Trial, asked: set[str], record: bool = True, upcoming: Trial | None = None
    ) -> None:
        self.player.prepare(trial.clip_path, trial.clip, trial.audio)
        log = self._show_clip(trial)
        if upcoming is not None:
            self.player.prefetch(upcoming.clip_path, upcoming.clip)
        if record:
            flips = [(f, t + self.unix_offset, d) for f, t, d in log.flips]
            self.store.append_frames(trial.trial, trial.clip_id, flips)
        for q in trial.questions:
            if q in asked:
                continue
            screen = self.ratings[q]
            key, onset, t = self._wait(screen.draw, RATING_KEYS, "rating", trial if record else None, q)
            if not record:
                continue
            self.store.append_answer(self._row(trial, q, int(key[-1]), onset, t, log.dropped))
            self.on_disk += 1
            if self.progress is not None:
                self.progress(self.on_disk, self.schedule.n_answers)

    def _row(self, trial: Trial, question: str, rating: int, onset: float, t: float, dropped: int) -> dict:
        i = self.info
        return {
            "participant": i.participant,
            "sex": i.sex,
            "age": i.age,
            "group": i.group,
            "experiment": i.experiment,
            "exp1_participant": i.exp1_participant,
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
            "onset": round(onset + self.unix_offset, 6),
            "response_time": round(t + self.unix_offset, 6),
            "dropped_frames": dropped,
            "software": self.software,
        }

    # -- the whole session ------------------------------------------------------------------------------
    def _check_audio(self) -> None:
        """Blocks with sound need an audio device: a real participant's session stops here without one."""
        with_sound = [t for t in self.schedule.trials if t.audio]
        if not self.realtime or not with_sound:
            return
        if self.player.sound(with_sound[0].clip_path) is not None:
            return
        if self.player.audio_available is None:
            raise ToonfaceError(
                f"clip {with_sound[0].clip_id!r} has no audio track, but block "
                f"{with_sound[0].block} is played with sound",
                path=with_sound[0].clip_path,
            )
        msg = f"no audio device: block {with_sound[0].block} is played with sound"
        if isinstance(self.responder, SimulatedParticipant):
            print(f"toonface: warning: {msg}; the simulated session goes on silently", file=sys.stderr)
            return
        raise ToonfaceError(msg)

    def run(self) -> SessionResult:
        done = check_resume(self.store, self.schedule, self.info)
        self.on_disk = done
        planned = self.schedule.answers
        answered_before = set(planned[:done])
        quit_ = False
        self._check_audio()
        try:
            if done == 0:
                self.message(INSTRUCTIONS)
                if self.config.practice_trial:
                    self.message(PRACTICE)
                    first = [t for t in self.schedule.trials if t.block == 1]
                    rng = random.Random(f"toonface:practice:{self.schedule.seed}:{self.info.participant}")
                    self.run_trial(rng.choice(first), set(), record=False)
            elif done < len(planned):
                self.message(RESUME)
            previous_block = None
            trials = self.schedule.trials
            for i, trial in enumerate(trials):
                asked = {q for q in trial.questions if (trial.trial, q) in answered_before}
                if len(asked) == len(trial.questions):
                    previous_block = trial.block
                    continue
                if (
                    previous_block is not None
                    and trial.block != previous_block
                    and self.config.break_between_blocks
                ):
                    sound = " (with sound)" if trial.audio else " (without sound)"
                    self.message(BREAK.format(block=trial.block, blocks=self.config.n_blocks, sound=sound))
                previous_block = trial.block
                self.run_trial(trial, asked, upcoming=trials[i + 1] if i + 1 < len(trials) else None)
            self.message(THANKS)
        except _Quit:
            quit_ = True
        finally:
            self.player.close()
        return SessionResult(
            answered=self.on_disk - done,
            on_disk=self.on_disk,
            planned=len(planned),
            completed=self.on_disk == len(planned),
            quit=quit_,
        )


def run_session(
    config: StudyConfig,
    schedule: Schedule,
    info: ParticipantInfo,
    store: ResponseStore,
    responder: Responder | None = None,
    *,
    fullscreen: bool | None = None,
    window_size: tuple[int, int] | None = None,
    realtime: bool = True,
    frame_step: int = 1,
    progress: ProgressCallback | None = None,
) -> SessionResult:
    """Open the window, run the session, close the window and the store.

    Parameters
    ----------
    config, schedule, info, store
        The ``[study]`` table, this participant's schedule, who they are, and the open response store.
    responder
        :class:`Responder` (a real participant, the default) or :class:`SimulatedParticipant`.
    fullscreen, window_size
        Default: ``config.fullscreen`` and ``config.player.window_size``.
    realtime, frame_step
        False / n for simulated sessions (no vsync or waits, every n-th clip frame).
    progress
        Called with (answers on disk, planned answers) after every saved answer.
    """
    win = open_window(config, config.fullscreen if fullscreen is None else fullscreen, window_size, realtime)
    try:
        session = Session(
            config, schedule, info, store, responder or Responder(), win, realtime, frame_step, progress
        )
        return session.run()
    finally:
        store.close()
        win.close()
