"""The rating experiment in PsychoPy: one window, one session, every answer saved at once.

:func:`run_session` opens the window, puts a "loading" screen up at once
(the player and the screens take a moment to build), and runs the trial loop
of :mod:`study.trialloop` with a :class:`WindowPresenter`: the fixation
cross, the clip (:class:`study.player.FramePlayer`), the 7-point scale
answered with the number keys 1-7 (row or keypad), message screens waiting
for SPACE, ESC asking for confirmation.  Everything answered so far is
already on disk.

Real participants and simulated ones go through the same code: the
:class:`~study.responders.Responder` is told which screen is up and may
name a key, which is injected into PsychoPy's key buffer, exactly where a
real key press lands; the session then reads keys from that buffer.  With
``realtime=False`` the session flips without vsync or waits and shows every
``frame_step``-th clip frame.

A waiting screen is drawn once, then the keyboard is polled every
:data:`POLL_SECONDS` with a sleep in between (the screen redrawn every
:data:`REDRAW_SECONDS`), so a participant reading the instructions costs a
few per cent of a core, not all of it (``tests/test_study_lab.py``
measures it with real X key events).  The mouse cursor is hidden.

This module and :mod:`study.player`, :mod:`study.screens` are the only ones
that import psychopy.
"""

from __future__ import annotations

import os
import time

from psychopy import core, event, logging, visual

from common.errors import ToonfaceError
from data_schema.study import StudyConfig
from study.design import Schedule, Trial
from study.player import FramePlayer
from study.responders import ParticipantInfo, Responder
from study.screens import CONFIRM_QUIT, LOADING, FixationScreen, MessageScreen, RatingScreen
from study.store import ResponseStore, software_versions
from study.trialloop import PlaybackLog, ProgressCallback, Quit, SessionResult, run_trials

__all__ = ["POLL_SECONDS", "REDRAW_SECONDS", "WindowPresenter", "open_window", "run_session"]

# the number row and the keypad (pyglet names keypad keys num_1 .. num_7)
RATING_KEYS = [str(i) for i in range(1, 8)] + [f"num_{i}" for i in range(1, 8)]
POLL_SECONDS = 0.005  # key times are exact to this (a Likert answer's rt needs no better)
REDRAW_SECONDS = 0.5  # a waiting screen is drawn again this often (a window uncovered, a compositor)


def open_window(
    config: StudyConfig, fullscreen: bool, size: tuple[int, int] | None, realtime: bool
) -> visual.Window:
    """The session's one window (pyglet), mouse cursor hidden; fullscreen or a window of ``size``.

    A window PsychoPy cannot open (an OpenGL older than 2.0, a display gone
    since the check) is one ToonfaceError line (``tests/test_study_preflight.py``).
    """
    logging.console.setLevel(logging.ERROR)
    opts = config.player
    try:
        win = visual.Window(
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
    except Exception as exc:
        why = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        display = os.environ.get("DISPLAY", "")
        raise ToonfaceError(f"PsychoPy cannot open its window on display {display!r}: {why}") from None
    win.mouseVisible = False
    return win


class WindowPresenter:
    """The :class:`study.trialloop.Presenter` of a PsychoPy window."""

    def __init__(
        self,
        config: StudyConfig,
        win: visual.Window,
        responder: Responder,
        realtime: bool = True,
        frame_step: int = 1,
        require_audio: bool = False,
        sound: bool = True,
    ) -> None:
        self.config, self.win, self.responder, self.realtime = config, win, responder, realtime
        self.player = FramePlayer(
            win,
            config.player.clip_height,
            realtime=realtime,
            frame_step=frame_step,
            volume=config.player.volume,
            require_audio=require_audio,
        )
        if not sound:
            self.player.audio_available = False  # no device was found: never load psychopy.sound
        self.fixation = FixationScreen(win)
        self.ratings = {q.id: RatingScreen(win, q) for q in config.questions}
        self.confirm = MessageScreen(win, CONFIRM_QUIT, footer="")
        self._messages: dict[str, MessageScreen] = {}
        self.software = software_versions()
        self.unix_offset = time.time() - core.getTime()

    # -- keys ---------------------------------------------------------------------------------------
    def _shown(self, screen: str, trial: Trial | None = None, question: str | None = None) -> None:
        key = self.responder.key_for(screen, trial, question)
        if key:
            event._onPygletKey(key, 0, emulated=True)

    def _poll(self, draw, keys: list[str]) -> tuple[str, float]:
        """The first of ``keys`` pressed and its time (core clock); sleeps between polls."""
        next_redraw = core.getTime() + REDRAW_SECONDS
        while True:
            pressed = event.getKeys(keyList=keys, timeStamped=True)
            if pressed:
                return pressed[0][0], pressed[0][1]
            now = core.getTime()
            if now >= next_redraw:
                draw()
                self.win.flip()
                next_redraw = now + REDRAW_SECONDS
            else:
                time.sleep(POLL_SECONDS)

    def _wait(
        self, draw, keys: list[str], screen: str, trial: Trial | None = None, question: str | None = None
    ) -> tuple[str, float, float]:
        """Show a screen until one of ``keys``; (key, onset, key time), core clock.  ESC: quit?"""
        event.clearEvents("keyboard")
        draw()
        self.win.flip()
        onset = core.getTime()
        self._shown(screen, trial, question)
        while True:
            key, t = self._poll(draw, [*keys, "escape"])
            if key != "escape":
                return key, onset, t
            self.confirm_quit()
            event.clearEvents("keyboard")
            draw()
            self.win.flip()
            self._shown(screen, trial, question)

    def confirm_quit(self) -> None:
        event.clearEvents("keyboard")
        self.confirm.draw()
        self.win.flip()
        self._shown("confirm")
        key, _ = self._poll(self.confirm.draw, ["y", "n"])
        if key == "y":
            raise Quit

    # -- screens ------------------------------------------------------------------------------------
    def message(self, text: str) -> None:
        if text not in self._messages:
            self._messages[text] = MessageScreen(self.win, text)
        self._wait(self._messages[text].draw, ["space"], "message")

    def prepare(self, trial: Trial) -> None:
        self.player.prepare(trial.clip_path, trial.clip, trial.audio)

    def prefetch(self, trial: Trial) -> None:
        self.player.prefetch(trial.clip_path, trial.clip)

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

    def clip(self, trial: Trial) -> PlaybackLog:
        self._fixate()
        self._shown("clip", trial)
        log = self.player.play(trial.clip_path, trial.clip, trial.audio, check_escape=self._escape_pressed)
        self.win.flip()
        log.flips = [(f, t + self.unix_offset, d) for f, t, d in log.flips]
        return log

    def rating(self, trial: Trial | None, question: str) -> tuple[int, float, float]:
        key, onset, t = self._wait(self.ratings[question].draw, RATING_KEYS, "rating", trial, question)
        return int(key[-1]), onset + self.unix_offset, t + self.unix_offset

    def close(self) -> None:
        self.player.close()


def run_session(
    config: StudyConfig,
    schedule: Schedule,
    info: ParticipantInfo,
    store: ResponseStore,
    responder: Responder | None = None,
    *,
    fullscreen: bool = True,
    window_size: tuple[int, int] | None = None,
    realtime: bool = True,
    frame_step: int = 1,
    progress: ProgressCallback | None = None,
    require_audio: bool = False,
    sound: bool = True,
) -> SessionResult:
    """Open the window, show "loading", run the session, close the window and the store.

    Parameters
    ----------
    config, schedule, info, store
        The ``[study]`` table, this participant's schedule, who they are, and the open response store
        (its answers already checked against the schedule).
    responder
        :class:`Responder` (a real participant, the default) or a simulated one.
    fullscreen, window_size
        Fullscreen, or a window of ``window_size`` (default ``config.player.window_size``).
    realtime, frame_step
        False / n for simulated sessions (no vsync or waits, every n-th clip frame).
    progress
        Called with (answers on disk, planned answers) after every saved answer.
    require_audio
        A clip's sound that cannot be loaded stops the session (a real participant's).
    sound
        False: blocks with sound play muted (a simulated participant on a machine without a device).

    The store is closed whatever happens (:meth:`ResponseStore.close` removes
    the session's files if no answer is on disk).
    """
    responder = responder or Responder()
    try:
        win = open_window(config, fullscreen, window_size, realtime)
        try:
            MessageScreen(win, LOADING, footer="").draw()
            win.flip()
            responder.key_for("loading")
            presenter = WindowPresenter(config, win, responder, realtime, frame_step, require_audio, sound)
            try:
                return run_trials(config, schedule, info, store, presenter, progress)
            finally:
                presenter.close()
        finally:
            win.close()
    finally:
        store.close()
