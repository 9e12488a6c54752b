"""The model observer: a simulated participant's rating of the clip on screen (plain Python and numpy).

The one rating model of the project (``[simulation.model]``,
:class:`data_schema.simulation.RatingModel`).  For participant ``p``,
question ``q`` and clip ``c``::

    latent = intercept_q + sum_k (w_qk + b_pqk) z_ck + u_p + e
    rating = 1 + #{thresholds below latent}

``z_ck`` is property ``k`` of clip ``c`` (``clips/properties.json``,
:mod:`data_schema.clip_properties`) as a z score over the clips of the
properties file (:func:`standardize`); ``u_p``, ``b_pqk`` and ``e`` are the
random intercept, the random slopes and the per-answer noise.  Nothing in
the model names a condition, so clips that look alike get the same ratings
whatever their labels (``tests/test_study_observer.py``).

Two ways to draw from it, the same model:

- :meth:`Observer.rating`: one answer of a session (``study run --simulate``,
  ``study simulate``); every draw comes from a generator seeded by the study
  seed, the person's experiment-1 id and the answer, so a resumed session
  gives exactly the answers an uninterrupted one would, and a person keeps
  the same intercept and slopes in both experiments;
- :func:`sample_ratings`: many whole studies at once in numpy (the power and
  calibration simulations of :mod:`protocol.power`).
"""

from __future__ import annotations

import random
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from common.errors import ToonfaceError
from data_schema.clip_properties import PropertiesFile, load_properties
from data_schema.simulation import RatingModel

__all__ = ["Observer", "load_observer", "sample_ratings", "standardize", "to_rating"]


def standardize(props: PropertiesFile, names: Sequence[str]) -> dict[str, NDArray[np.float64]]:
    """Each clip's properties ``names`` as z scores over the clips of ``props``.

    A property's mean and sd are over the clips that have it (population sd);
    a clip without it (null), and every clip of a property with no spread
    (sd below 1e-12 of its scale), get 0: the observer then cannot tell the
    clips apart on it.  So when every clip is the same clip, every z is 0.
    """
    out = {c.clip_id: np.zeros(len(names)) for c in props.clips}
    for k, name in enumerate(names):
        vals = {c.clip_id: c.properties.get(name) for c in props.clips}
        have = np.array([v for v in vals.values() if v is not None], dtype=float)
        if have.size < 2:
            continue
        mean, sd = float(have.mean()), float(have.std())
        if sd <= 1e-12 * max(1.0, abs(mean)):
            continue
        for cid, v in vals.items():
            if v is not None:
                out[cid][k] = (float(v) - mean) / sd
    return out


def to_rating(latent: NDArray[np.float64] | float, thresholds: Sequence[float]) -> NDArray[np.int8] | int:
    """The 1..7 rating of a latent score: 1 + the number of thresholds below it."""
    r = np.searchsorted(np.asarray(thresholds, float), latent, side="left") + 1
    return int(r) if np.ndim(r) == 0 else r.astype(np.int8)


class Observer:
    """A :class:`RatingModel` and the standardized properties of the clips it can be shown."""

    def __init__(self, model: RatingModel, z: Mapping[str, NDArray[np.float64]]) -> None:
        self.model = model
        self.names = model.properties_used()
        self.z = dict(z)

    @classmethod
    def from_properties(cls, model: RatingModel, props: PropertiesFile) -> Observer:
        return cls(model, standardize(props, model.properties_used()))

    def weights(self, question: str) -> NDArray[np.float64]:
        per = self.model.weights.get(question, {})  # type: ignore[call-overload]
        return np.array([per.get(n, 0.0) for n in self.names])

    def check_covers(self, clip_ids: Sequence[str], source: str | Path | None = None) -> None:
        """ToonfaceError (one line) if some clip the session shows has no properties."""
        if not self.names:
            return
        for cid in clip_ids:
            if cid not in self.z:
                raise ToonfaceError(
                    f"clip {cid!r} has no properties: the model observer needs "
                    f"{', '.join(self.names)} of every clip shown (toonface study properties)",
                    path=source,
                )

    def expected_latent(self, clip_id: str, question: str) -> float:
        """The latent score's mean over people and answers (the fixed part)."""
        z = self.z.get(clip_id, np.zeros(len(self.names)))
        base = float(self.model.intercepts.get(question, 0.0))  # type: ignore[call-overload]
        return base + float(self.weights(question) @ z)

    def rating(
        self, seed: int, exp1_participant: str, experiment: str, trial: int, clip_id: str, question: str
    ) -> int:
        """The rating (1..7) one simulated participant gives to one question after one trial."""
        m = self.model
        u = random.Random(f"toonface:intercept:{seed}:{exp1_participant}")
        intercept = u.gauss(0.0, m.participant_sd) if m.participant_sd > 0 else 0.0
        per = m.weights.get(question, {})  # type: ignore[call-overload]
        slopes = np.zeros(len(self.names))
        if m.slope_sd > 0:
            for k, name in enumerate(self.names):
                if name in per:
                    g = random.Random(f"toonface:slope:{seed}:{exp1_participant}:{question}:{name}")
                    slopes[k] = g.gauss(0.0, m.slope_sd)
        e = random.Random(f"toonface:answer:{seed}:{exp1_participant}:{experiment}:{trial}:{question}")
        noise = e.gauss(0.0, m.noise_sd) if m.noise_sd > 0 else 0.0
        z = self.z.get(clip_id, np.zeros(len(self.names)))
        latent = self.expected_latent(clip_id, question) + float(slopes @ z) + intercept + noise
        return int(to_rating(latent, m.thresholds))


def load_observer(model: RatingModel, properties: str | Path | None) -> Observer:
    """The observer of ``model`` on the clips of a properties file.

    A model that weighs no property needs no file (``properties`` may be
    None or missing); one that does gets a one-line ToonfaceError naming the
    file when it is missing.
    """
    if not model.properties_used():
        return Observer(model, {})
    if properties is None or not Path(properties).is_file():
        raise ToonfaceError(
            "the model observer needs the clips' properties ("
            + ", ".join(model.properties_used())
            + "): write them with `toonface study properties` or give --properties",
            path=properties,
        )
    return Observer.from_properties(model, load_properties(properties))


def sample_ratings(
    model: RatingModel,
    z: NDArray[np.float64],
    questions: Sequence[str],
    names: Sequence[str],
    studies: int,
    participants: int,
    repetitions: int,
    rng: np.random.Generator,
) -> NDArray[np.int8]:
    """Ratings of many studies at once: shape (studies, participants, questions, clips, repetitions).

    ``z`` is (clips, properties ``names``): the standardized properties of the
    clips shown.  Each study draws its participants' intercepts and slopes
    afresh; every answer draws its own noise.  The model is the one of
    :meth:`Observer.rating` (tested to agree in distribution in
    ``tests/test_study_observer.py``).
    """
    z = np.asarray(z, float)
    n_q, n_k = len(questions), len(names)
    w = np.array([[model.weights.get(q, {}).get(n, 0.0) for n in names] for q in questions])  # type: ignore[call-overload]
    mask = np.array([[n in model.weights.get(q, {}) for n in names] for q in questions], float)  # type: ignore[call-overload]
    base = np.array([model.intercepts.get(q, 0.0) for q in questions])  # type: ignore[call-overload]
    shape = (studies, participants, n_q)
    slopes = w + (rng.standard_normal((*shape, n_k)) * model.slope_sd * mask if n_k else 0.0)
    mean = np.einsum("spqk,ck->spqc", slopes, z) if n_k else np.zeros((*shape, z.shape[0]))
    mean += base[None, None, :, None]
    mean += rng.standard_normal((studies, participants, 1, 1)) * model.participant_sd
    latent = mean[..., None] + rng.standard_normal((*mean.shape, repetitions)) * model.noise_sd
    return to_rating(latent, model.thresholds)  # type: ignore[return-value]
