"""A simulated participant's session without a window: the same trial loop, schedule, store and fsync.

:class:`HeadlessPresenter` shows nothing: each "screen" asks the
:class:`~study.responders.SimulatedParticipant` for the key it would press
on it and acts on that key as the window session does (a number answers,
ESC asks "quit?", Y quits), so a headless session writes the answers a
windowed one writes (``tests/test_study_session.py`` compares both with the
rating model).  No frame is put on a screen, so the frame log gets no rows
and ``dropped_frames`` is 0; the ``software`` column ends in
``presenter=headless``.  No psychopy import.
"""

from __future__ import annotations

import time

from data_schema.study import StudyConfig
from study.design import Schedule, Trial
from study.responders import ParticipantInfo, SimulatedParticipant
from study.store import ResponseStore, software_versions
from study.trialloop import PlaybackLog, ProgressCallback, Quit, SessionResult, run_trials

RATING_KEYS = {str(i): i for i in range(1, 8)} | {f"num_{i}": i for i in range(1, 8)}


class HeadlessPresenter:
    """The :class:`study.trialloop.Presenter` of a simulated participant with no window."""

    def __init__(self, responder: SimulatedParticipant) -> None:
        self.responder = responder
        self.software = software_versions() + ";presenter=headless"

    def _key(self, screen: str, trial: Trial | None = None, question: str | None = None) -> str | None:
        return self.responder.key_for(screen, trial, question)

    def message(self, text: str) -> None:
        while self._key("message") == "escape":
            self.confirm_quit()

    def prepare(self, trial: Trial) -> None:
        pass

    def prefetch(self, trial: Trial) -> None:
        pass

    def clip(self, trial: Trial) -> PlaybackLog:
        return PlaybackLog(aborted=self._key("clip", trial) == "escape")

    def confirm_quit(self) -> None:
        key = self._key("confirm")
        if key == "y":
            raise Quit
        if key != "n":
            raise ValueError(f"a simulated participant answered {key!r} to 'quit?'")

    def rating(self, trial: Trial | None, question: str) -> tuple[int, float, float]:
        while True:
            onset = time.time()
            key = self._key("rating", trial, question)
            if key == "escape":
                self.confirm_quit()
                continue
            if key not in RATING_KEYS:
                raise ValueError(f"a simulated participant pressed {key!r} on a rating screen")
            return RATING_KEYS[key], onset, time.time()


def run_headless_session(
    config: StudyConfig,
    schedule: Schedule,
    info: ParticipantInfo,
    store: ResponseStore,
    responder: SimulatedParticipant,
    progress: ProgressCallback | None = None,
) -> SessionResult:
    """Run a simulated session without a window; closes the store (see :meth:`ResponseStore.close`)."""
    try:
        return run_trials(config, schedule, info, store, HeadlessPresenter(responder), progress)
    finally:
        store.close()
