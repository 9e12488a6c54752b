"""What the experiment's screens say (plain Python: the headless and the window session share it)."""

from __future__ import annotations

INSTRUCTIONS = (
    "In this experiment you will watch short animations of a cartoon character's face.\n\n"
    "After each animation, answer the questions with the number keys 1 to 7.\n"
    "'Cartoony' means a highly stylized cartoon animation, as in animated movies, "
    "with highly exaggerated facial expressions.\n\n"
    "The lips follow the actor's recording in every clip: please do not judge "
    "how well the lips match the audio."
)
PRACTICE = "First, one practice animation (its answers are not recorded)."
RESUME = "Welcome back: the experiment continues where it stopped."
BREAK = "Take a short break.\n\nNext: block {block} of {blocks}{sound}."
THANKS = "Thank you for taking part!\n\nThe experiment is over."
CONFIRM_QUIT = "Quit the experiment?\n\nEverything answered so far is saved.\n\nY = quit,  N = continue"
LOADING = "Loading the experiment ..."
