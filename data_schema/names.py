"""The design's names, defined once: conditions, emotions, questions, experiments and methods.

Ids are lower case, as in the response table (:mod:`data_schema.responses`);
the ``*_NAMES`` give the paper's words for them (Tables 1-2).  Every stage
takes them from here.
"""

from __future__ import annotations

from typing import Literal, get_args

Condition = Literal["artist", "mocap", "distance", "sax", "hmm", "distance-refined", "hmm-refined"]
Emotion = Literal["anger", "happiness"]
QuestionId = Literal["expressive", "appealing", "cartoony", "message"]
Experiment = Literal["unrefined", "refined"]
MatcherMethod = Literal["distance", "sax", "hmm"]  # the paper's matchers
Baseline = Literal["bridge", "decimate", "cartoon"]  # what a user would pick instead (stylize.baselines)
Method = Literal[MatcherMethod, Baseline]  # toonface stylize --method

CONDITIONS: tuple[str, ...] = get_args(Condition)
REFINED_CONDITIONS: tuple[str, ...] = ("distance-refined", "hmm-refined")
UNREFINED_CONDITIONS: tuple[str, ...] = tuple(c for c in CONDITIONS if c not in REFINED_CONDITIONS)
EMOTIONS: tuple[str, ...] = get_args(Emotion)
QUESTION_IDS: tuple[str, ...] = get_args(QuestionId)
EXPERIMENTS: tuple[str, ...] = get_args(Experiment)
MATCHER_METHODS: tuple[str, ...] = get_args(MatcherMethod)
BASELINES: tuple[str, ...] = get_args(Baseline)
METHODS: tuple[str, ...] = get_args(Method)
#: the animation types each experiment's analysis compares (experiment 2 joins experiment 1's)
EXPERIMENT_CONDITIONS: dict[str, tuple[str, ...]] = {"unrefined": UNREFINED_CONDITIONS, "refined": CONDITIONS}

# the paper's words for the ids
CONDITION_NAMES: dict[str, str] = {
    "artist": "artist-created",
    "mocap": "motion-capture",
    "distance": "distance measure",
    "sax": "SAX",
    "hmm": "HMM",
    "distance-refined": "distance measure refined",
    "hmm-refined": "HMM refined",
}
QUESTION_NAMES: dict[str, str] = {
    "expressive": "Expressiveness",
    "appealing": "Appeal",
    "cartoony": "Cartooniness",
    "message": "Expression of the message",
}
EMOTION_ADJECTIVES: dict[str, str] = {"anger": "angry", "happiness": "happy"}
