"""Ratings of simulated participants (plain Python, no psychopy).

The model (``[simulation.model]``, :class:`study.config.RatingModel`)::

    rating = clip(round(mu[condition, emotion, question] + u_p + v_pcq + e), 1, 7)
    u_p   ~ N(0, participant_sd)             once per person (random intercept)
    v_pcq ~ N(0, participant_condition_sd)   once per person, condition and question
    e   ~ N(0, noise_sd)         per answer

Every draw comes from a generator seeded by the study seed, the person's
experiment-1 id and the answer's (experiment, trial, question), so a resumed
session gives exactly the answers an uninterrupted one would have, and the
same person keeps the same intercept in both experiments.
"""

from __future__ import annotations

import random

from data_schema.simulation import RatingModel


def participant_intercept(model: RatingModel, seed: int, exp1_participant: str) -> float:
    """The random intercept u_p of one person (the same in both experiments)."""
    rng = random.Random(f"toonface:intercept:{seed}:{exp1_participant}")
    return rng.gauss(0.0, model.participant_sd) if model.participant_sd > 0 else 0.0


def simulated_rating(
    model: RatingModel,
    seed: int,
    exp1_participant: str,
    experiment: str,
    trial: int,
    condition: str,
    emotion: str,
    question: str,
) -> int:
    """The rating (1..7) a simulated participant gives to one question after one trial."""
    mu = model.mean(condition, emotion, question)
    u = participant_intercept(model, seed, exp1_participant)
    v = 0.0
    if model.participant_condition_sd > 0:
        slope = random.Random(f"toonface:slope:{seed}:{exp1_participant}:{condition}:{question}")
        v = slope.gauss(0.0, model.participant_condition_sd)
    rng = random.Random(f"toonface:answer:{seed}:{exp1_participant}:{experiment}:{trial}:{question}")
    e = rng.gauss(0.0, model.noise_sd) if model.noise_sd > 0 else 0.0
    return int(min(7, max(1, round(mu + u + v + e))))
