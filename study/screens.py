"""The experiment's screens: messages, fixation cross and the 7-point rating scale.

All stimuli are made once per session (text layout is the slow part of a
PsychoPy frame) and drawn in "height" units, so the layout is the same in a
128-pixel test window and on a lab monitor.  What they say is :mod:`study.texts`.
"""

from __future__ import annotations

from psychopy import visual

from data_schema.study import Question
from study.texts import BREAK, CONFIRM_QUIT, INSTRUCTIONS, LOADING, PRACTICE, RESUME, THANKS

__all__ = [
    "BREAK",
    "CONFIRM_QUIT",
    "INSTRUCTIONS",
    "LOADING",
    "PRACTICE",
    "RESUME",
    "THANKS",
    "FixationScreen",
    "MessageScreen",
    "RatingScreen",
]

SCALE_POINTS = 7
TEXT_COLOUR = (0.9, 0.9, 0.9)


class MessageScreen:
    """A centred message with a "press space" line."""

    def __init__(self, win: visual.Window, text: str, footer: str = "Press SPACE to continue.") -> None:
        self.win = win
        self.text = visual.TextStim(
            win, text=text, height=0.04, wrapWidth=1.2, color=TEXT_COLOUR, units="height", pos=(0, 0.05)
        )
        self.footer = visual.TextStim(
            win, text=footer, height=0.03, color=TEXT_COLOUR, units="height", pos=(0, -0.35)
        )

    def draw(self) -> None:
        self.text.draw()
        self.footer.draw()


class FixationScreen:
    """The fixation cross shown before each clip."""

    def __init__(self, win: visual.Window) -> None:
        self.cross = visual.TextStim(win, text="+", height=0.08, color=TEXT_COLOUR, units="height")

    def draw(self) -> None:
        self.cross.draw()


class RatingScreen:
    """One question with its 7-point scale: numbered boxes 1..7, the paper's anchors under 1 and 7."""

    def __init__(self, win: visual.Window, question: Question) -> None:
        self.question = question
        self.text = visual.TextStim(
            win,
            text=question.text,
            height=0.045,
            wrapWidth=1.2,
            color=TEXT_COLOUR,
            units="height",
            pos=(0, 0.2),
        )
        xs = [(-0.45 + 0.9 * i / (SCALE_POINTS - 1)) for i in range(SCALE_POINTS)]
        self.boxes = [
            visual.Rect(
                win,
                width=0.09,
                height=0.09,
                pos=(x, 0),
                lineColor=TEXT_COLOUR,
                fillColor=None,
                units="height",
            )
            for x in xs
        ]
        self.numbers = [
            visual.TextStim(win, text=str(i + 1), height=0.05, color=TEXT_COLOUR, units="height", pos=(x, 0))
            for i, x in enumerate(xs)
        ]
        self.low = visual.TextStim(
            win, text=f"1 = {question.low}", height=0.03, color=TEXT_COLOUR, units="height", pos=(xs[0], -0.1)
        )
        self.high = visual.TextStim(
            win,
            text=f"7 = {question.high}",
            height=0.03,
            color=TEXT_COLOUR,
            units="height",
            pos=(xs[-1], -0.1),
        )
        self.prompt = visual.TextStim(
            win, text="Press a number key 1-7.", height=0.03, color=TEXT_COLOUR, units="height", pos=(0, -0.3)
        )

    def draw(self) -> None:
        self.text.draw()
        for box, number in zip(self.boxes, self.numbers, strict=True):
            box.draw()
            number.draw()
        self.low.draw()
        self.high.draw()
        self.prompt.draw()
