"""The ids of conditions, emotions and questions (lower case, as in the response table)."""

from __future__ import annotations

from typing import Literal

UNREFINED_CONDITIONS: tuple[str, ...] = ("artist", "mocap", "distance", "sax", "hmm")
REFINED_CONDITIONS: tuple[str, ...] = ("distance-refined", "hmm-refined")
CONDITIONS: tuple[str, ...] = UNREFINED_CONDITIONS + REFINED_CONDITIONS
EMOTIONS: tuple[str, ...] = ("anger", "happiness")
QUESTION_IDS: tuple[str, ...] = ("expressive", "appealing", "cartoony", "message")

Condition = Literal["artist", "mocap", "distance", "sax", "hmm", "distance-refined", "hmm-refined"]
Emotion = Literal["anger", "happiness"]
QuestionId = Literal["expressive", "appealing", "cartoony", "message"]
