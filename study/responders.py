"""Who presses the keys: a real participant, or a simulated one, a model observer (plain Python).

A :class:`Responder` is told which screen is up and answers with the key it
presses, or None (a real participant presses their own keys).  The window
session injects that key into PsychoPy's key buffer (``event._onPygletKey(...,
emulated=True)``, what PsychoPy's own tests use), exactly where a real key
press lands, and reads it from there like any other; the headless session
(:mod:`study.headless`) takes the key directly.  So a simulated participant
gives the same answers with and without a window.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from study.design import Trial
from study.observer import Observer


@dataclass(frozen=True)
class ParticipantInfo:
    """Who is being tested (the fixed columns of every response row)."""

    participant: str
    sex: str
    age: int | None
    group: int
    experiment: str
    exp1_participant: str
    session: int


class Responder:
    """A real participant: the keyboard is theirs, nothing to press."""

    def key_for(self, screen: str, trial: Trial | None = None, question: str | None = None) -> str | None:
        """Called once a screen waiting for a key is on the display; the key to press, or None."""
        return None


class ScreenAnnouncer(Responder):
    """A real participant, with every waiting screen announced on stdout (``screen <name> [trial] [q]``).

    For tests that drive a real session with real X key events (xdotool):
    they read which screen is up before they press its key.
    """

    def key_for(self, screen: str, trial: Trial | None = None, question: str | None = None) -> str | None:
        parts = ["screen", screen]
        if trial is not None:
            parts.append(str(trial.trial))
        if question:
            parts.append(question)
        print(" ".join(parts), file=sys.stdout, flush=True)
        return None


class SimulatedParticipant(Responder):
    """Presses keys like a participant; its ratings are the model observer's (:mod:`study.observer`).

    ``quit_at`` / ``quit_at_clip``: press ESC (and confirm with Y) at the n-th
    rating screen / while the n-th clip of this run plays (1-based); for
    testing the clean exit.
    """

    def __init__(
        self,
        observer: Observer,
        seed: int,
        info: ParticipantInfo,
        quit_at: int | None = None,
        quit_at_clip: int | None = None,
    ) -> None:
        self.observer, self.seed, self.info = observer, seed, info
        self.quit_at, self.quit_at_clip = quit_at, quit_at_clip
        self.ratings_seen = 0
        self.clips_seen = 0

    def key_for(self, screen: str, trial: Trial | None = None, question: str | None = None) -> str | None:
        if screen == "rating":
            self.ratings_seen += 1
            if self.quit_at is not None and self.ratings_seen == self.quit_at:
                return "escape"
            if trial is None:  # practice: not recorded
                return "4"
            rating = self.observer.rating(
                self.seed,
                self.info.exp1_participant,
                self.info.experiment,
                trial.trial,
                trial.clip_id,
                question or "",
            )
            # even trials on the keypad: both key sets a participant may use go through the session
            return f"num_{rating}" if trial.trial % 2 == 0 else str(rating)
        if screen == "clip":
            self.clips_seen += 1
            if self.quit_at_clip is not None and self.clips_seen == self.quit_at_clip:
                return "escape"
            return None
        if screen == "confirm":
            return "y"
        if screen == "loading":
            return None
        return "space"
