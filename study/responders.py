"""Who presses the keys: a real participant, or a simulated one with ratings from the model.

A :class:`Responder` is told which screen is up; the simulated participant
injects its key into PsychoPy's key buffer (``event._onPygletKey(...,
emulated=True)``, what PsychoPy's own tests use), exactly where a real key
press lands, and the session reads it from there like any other.
"""

from __future__ import annotations

from dataclasses import dataclass

from psychopy import event

from data_schema.simulation import RatingModel
from study.design import Trial
from study.ratings import simulated_rating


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
    """A real participant: the keyboard is theirs, nothing to do."""

    def screen_shown(self, screen: str, trial: Trial | None = None, question: str | None = None) -> None:
        """Called once a screen waiting for a key is on the display."""


class SimulatedParticipant(Responder):
    """Presses keys like a participant, with ratings from the rating model.

    ``quit_at`` / ``quit_at_clip``: press ESC (and confirm with Y) at the n-th
    rating screen / while the n-th clip of this run plays (1-based); for
    testing the clean exit.
    """

    def __init__(
        self,
        model: RatingModel,
        seed: int,
        info: ParticipantInfo,
        quit_at: int | None = None,
        quit_at_clip: int | None = None,
    ) -> None:
        self.model, self.seed, self.info = model, seed, info
        self.quit_at, self.quit_at_clip = quit_at, quit_at_clip
        self.ratings_seen = 0
        self.clips_seen = 0

    def _press(self, key: str) -> None:
        event._onPygletKey(key, 0, emulated=True)

    def screen_shown(self, screen: str, trial: Trial | None = None, question: str | None = None) -> None:
        if screen == "rating":
            self.ratings_seen += 1
            if self.quit_at is not None and self.ratings_seen == self.quit_at:
                self._press("escape")
                return
            if trial is None:  # practice: not recorded
                self._press("4")
                return
            rating = simulated_rating(
                self.model,
                self.seed,
                self.info.exp1_participant,
                self.info.experiment,
                trial.trial,
                trial.condition,
                trial.emotion,
                question or "",
            )
            # even trials on the keypad: both key sets a participant may use go through the session
            self._press(f"num_{rating}" if trial.trial % 2 == 0 else str(rating))
        elif screen == "clip":
            self.clips_seen += 1
            if self.quit_at_clip is not None and self.clips_seen == self.quit_at_clip:
                self._press("escape")
        elif screen == "confirm":
            self._press("y")
        else:
            self._press("space")
