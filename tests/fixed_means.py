"""A named test fixture: fixed-means response tables of the paper's design, for the tables' layout.

Not the project's rating model (that is the model observer of
:mod:`study.observer`, which rates what a clip shows and holds no mean
rating): this fixture fixes a latent mean per question, condition and
emotion, shaped like the paper's Table 1, so tests of the analysis and its
table text have every kind of effect to lay out.  It lives under ``tests/``
only and is not shipped.

Experiment 1: 18 participants (7 female, 11 male), 5 animation types x 2
emotions x 2 examples x 3 repetitions; blocks 1-2 ask three questions per
clip (one emotion per block, order by group), block 3 asks the message
question of every clip.  Experiment 2: 14 of them rate the five refined
clips (anger: one distance-refined, two HMM-refined; happiness: one of each).
Ratings come from a latent linear model (participant offset + effects of
animation type, emotion and their interaction + noise), rounded to 1..7.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from data_schema.responses import QUESTIONS, RESPONSE_COLUMNS

CONDITIONS_EXP1: tuple[str, ...] = ("artist", "mocap", "distance", "sax", "hmm")
CONDITIONS_REFINED: tuple[str, ...] = ("distance-refined", "hmm-refined")
EMOTIONS: tuple[str, ...] = ("anger", "happiness")
# examples per refined condition and emotion, as the paper's animator refined them
REFINED_EXAMPLES: dict[tuple[str, str], int] = {
    ("distance-refined", "anger"): 1,
    ("hmm-refined", "anger"): 2,
    ("distance-refined", "happiness"): 1,
    ("hmm-refined", "happiness"): 1,
}
_REFINED = {"distance-refined": (4.6, 4.5), "hmm-refined": (5.3, 4.0)}
# latent mean rating per question, condition and emotion (anger, happiness), shaped like the
# paper's Table 1: expressiveness and message with animation type, emotion and their interaction;
# appeal with animation type only (the paper's means 5.25, 4.49, 4.2, 3.55, 3.67); cartooniness
# with animation type, its interactions with emotion and (see ``sex_shift``) with sex.
DEFAULT_EFFECTS: dict[str, dict[str, tuple[float, float]]] = {
    "expressive": {
        "artist": (5.6, 5.2),
        "mocap": (4.3, 4.3),
        "distance": (3.9, 3.6),
        "sax": (4.0, 3.7),
        "hmm": (5.4, 3.9),
        **_REFINED,
    },
    "appealing": {
        "artist": (5.25, 5.25),
        "mocap": (4.49, 4.49),
        "distance": (4.2, 4.2),
        "sax": (3.55, 3.55),
        "hmm": (3.67, 3.67),
        "distance-refined": (4.5, 4.5),
        "hmm-refined": (4.4, 4.4),
    },
    "cartoony": {
        "artist": (5.5, 5.3),
        "mocap": (3.6, 4.2),
        "distance": (3.8, 4.0),
        "sax": (3.7, 4.0),
        "hmm": (5.0, 3.9),
        **_REFINED,
    },
    "message": {
        "artist": (5.5, 5.3),
        "mocap": (5.0, 4.7),
        "distance": (4.1, 3.4),
        "sax": (3.9, 3.2),
        "hmm": (4.2, 3.3),
        **_REFINED,
    },
}


def _rows(
    pid: str,
    sex: str,
    group: int,
    experiment: str,
    exp1_id: str,
    clips: Sequence[tuple[str, str, int]],
    effects: dict[str, dict[str, tuple[float, float]]],
    offset: float,
    rng: np.random.Generator,
    repetitions: int,
    noise: float,
    sex_shift: float,
) -> list[dict]:
    emotions_first = list(EMOTIONS) if group == 1 else list(EMOTIONS[::-1])
    blocks = [(1, emotions_first[0], QUESTIONS[:3]), (2, emotions_first[1], QUESTIONS[:3])]
    blocks.append((3, None, QUESTIONS[3:]))
    trial, out = 0, []
    t0 = 1.7e9 + rng.uniform(0, 1e6)
    for block, emotion, questions in blocks:
        shown = [c for c in clips if emotion is None or c[1] == emotion]
        for rep in range(1, repetitions + 1):
            for i in rng.permutation(len(shown)):
                cond, emo, ex = shown[i]
                trial += 1
                for q in questions:
                    mu = effects[q][cond][EMOTIONS.index(emo)] + offset
                    if cond == "hmm" and q == "cartoony":
                        mu += sex_shift / 2 if sex == "female" else -sex_shift / 2
                    rating = int(np.clip(np.rint(mu + rng.normal(0, noise)), 1, 7))
                    rt = float(rng.gamma(4.0, 0.4))
                    t0 += 6.0
                    out.append(
                        {
                            "participant": pid,
                            "sex": sex,
                            "age": int(rng.integers(19, 45)),
                            "group": group,
                            "experiment": experiment,
                            "exp1_participant": exp1_id,
                            "block": block,
                            "trial": trial,
                            "repetition": rep,
                            "clip_id": f"{cond}_{emo}_{ex}",
                            "condition": cond,
                            "emotion": emo,
                            "example": ex,
                            "question": q,
                            "rating": rating,
                            "rt": rt,
                            "onset": t0,
                            "response_time": t0 + rt,
                            "dropped_frames": 0,
                            "software": "toonface=0.1.0;simulated",
                        }
                    )
    return out


def simulate_responses(
    n_female: int = 7,
    n_male: int = 11,
    seed: int = 0,
    repetitions: int = 3,
    examples: int = 2,
    effects: dict[str, dict[str, tuple[float, float]]] | None = None,
    noise: float = 0.9,
    subject_sd: float = 0.5,
    sex_shift: float = 1.2,
    refined: int = 0,
) -> pd.DataFrame:
    """Response rows of experiment 1 (and, if ``refined`` > 0, experiment 2).

    Parameters
    ----------
    n_female, n_male : int
        Participants of experiment 1 (the paper: 7 and 11).
    seed : int
        Seed of the one random generator.
    repetitions, examples : int
        Repetitions of each clip and examples per condition and emotion.
    effects : dict, optional
        Latent mean per question, condition and emotion (default shaped like
        the paper's Table 1); given questions replace the defaults.
    noise, subject_sd : float
        SD of an answer around its latent mean and of participants' offsets.
    sex_shift : float
        Extra cartooniness female participants give HMM clips and male
        participants take off (the paper's animation type x sex interaction).
    refined : int
        Number of experiment-1 participants who also take experiment 2 (the paper: 14).

    Returns
    -------
    DataFrame
        Columns ``RESPONSE_COLUMNS``, valid under the response schema.
    """
    rng = np.random.default_rng(seed)
    effects = {**DEFAULT_EFFECTS, **(effects or {})}
    clips1 = [(c, e, x) for c in CONDITIONS_EXP1 for e in EMOTIONS for x in range(1, examples + 1)]
    clips2 = [(c, e, x) for (c, e), n in REFINED_EXAMPLES.items() for x in range(1, n + 1)]
    sexes = ["female"] * n_female + ["male"] * n_male
    rows: list[dict] = []
    offsets = {}
    for i, sex in enumerate(sexes):
        pid = f"P{i + 1:02d}"
        offsets[pid] = rng.normal(0, subject_sd)
        group = 1 + i % 2
        rows += _rows(
            pid,
            sex,
            group,
            "unrefined",
            pid,
            clips1,
            effects,
            offsets[pid],
            rng,
            repetitions,
            noise,
            sex_shift,
        )
    if refined:
        # the refined experiment keeps both sexes, as the paper's 6 f / 8 m did
        chosen = sorted(rng.choice(len(sexes), size=refined, replace=False))
        for i in chosen:
            pid = f"P{i + 1:02d}"
            rows += _rows(
                f"R{i + 1:02d}",
                sexes[i],
                1 + i % 2,
                "refined",
                pid,
                clips2,
                effects,
                offsets[pid],
                rng,
                repetitions,
                noise,
                sex_shift,
            )
    return pd.DataFrame(rows, columns=list(RESPONSE_COLUMNS))
