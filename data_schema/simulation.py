"""The schema of the ``[simulation]`` table: simulated participants and their rating model.

Part of the study config (:mod:`data_schema.study`).  The rating model is a
model observer (:mod:`study.observer`): it rates a clip from its measured
properties (:mod:`data_schema.clip_properties`), never from its condition;
no default here is a rating of the paper or was fitted to its F values.
Checked by ``tests/test_study_observer.py`` and ``tests/test_study_design.py``.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from data_schema.clip_properties import PROPERTY_NAMES
from data_schema.names import QuestionId

__all__ = ["DEFAULT_WEIGHTS", "RatingModel", "SimulationConfig"]

_STRICT = ConfigDict(extra="forbid")


#: the a-priori weights of the model observer, per question: latent units per sd of the property
#: across the study's clips (a negative weight: the more of the property, the lower the rating).
#: Why each one, in words (also ``study/README.md``, "The model observer"):
DEFAULT_WEIGHTS: dict[str, dict[str, float]] = {
    # appeal falls with jitter (a shaky face looks unwell, not alive), rises with likeness to the
    # artist library (smaller style distance), and falls with lopsided brows and eyes
    "appealing": {"log_jitter": -0.5, "style_distance": -0.4, "lr_asymmetry": -0.2},
    # the message (block 3, with the sentence heard) rises with fidelity to the performance it was
    # acted with (a smaller RMS to the clip's mocap) and with the range of expression shown
    "message": {"rms_to_mocap": -0.5, "range": 0.3},
    # expressiveness rises with the range of expression and with how much the face moves on screen
    "expressive": {"range": 0.5, "motion_energy": 0.3},
    # cartooniness rises with likeness to the (cartoon) library and with holds, the animator's
    # stops that dense mocap never makes
    "cartoony": {"style_distance": -0.5, "holds": 0.4},
}


def _default_weights() -> dict[str, dict[str, float]]:
    return {q: dict(w) for q, w in DEFAULT_WEIGHTS.items()}


class RatingModel(BaseModel):
    """The model observer: how a simulated participant rates the clip on screen.

    For participant ``p``, question ``q`` and a clip with standardized properties
    ``z_k`` (each property's z score over the clips of the properties file; a
    property the clip lacks, or one with no spread, counts 0)::

        latent = intercept_q + sum_k (w_qk + b_pqk) z_k + u_p + e
        rating = 1 + #{thresholds below latent}            (1..7)

    with ``u_p ~ N(0, participant_sd)`` once per person (the random intercept),
    ``b_pqk ~ N(0, slope_sd)`` once per person, question and property the
    question weighs (random slopes: people differ in how much jitter bothers
    them) and ``e ~ N(0, noise_sd)`` per answer.  Nothing in it names a
    condition: what the observer rates is what the clip shows.  Defined once,
    used by every simulated answer (:mod:`study.observer`).
    """

    model_config = _STRICT

    weights: dict[QuestionId, dict[str, float]] = Field(
        default_factory=_default_weights,
        description=(
            "per question, property -> weight (latent units per sd of the property over the clips); "
            "defaults chosen a priori (DEFAULT_WEIGHTS): appeal falls with jitter, style distance and "
            "L/R asymmetry; the message rises with fidelity and range; expressiveness with range and "
            "motion energy; cartooniness with likeness to the library and holds"
        ),
    )
    intercepts: dict[QuestionId, float] = Field(
        default_factory=dict,
        description="latent intercept per question (default 0: the middle of the scale, no a-priori bias)",
    )
    participant_sd: float = Field(
        default=0.5,
        ge=0,
        description=(
            "sd of the random participant intercept (latent units; half the answer noise: people use "
            "the scale differently, but less than one answer differs from the next)"
        ),
    )
    slope_sd: float = Field(
        default=0.2,
        ge=0,
        description=(
            "sd of each random slope (latent units per sd of a property; 0.2 is less than half of the "
            "fixed weights, so a property's direction is shared by nearly everyone)"
        ),
    )
    noise_sd: float = Field(
        default=1.0, ge=0, description="sd of the per-answer noise (the latent unit: one category width)"
    )
    thresholds: list[float] = Field(
        default_factory=lambda: [-2.5, -1.5, -0.5, 0.5, 1.5, 2.5],
        description=(
            "the 6 increasing cut points between ratings 1|2, ..., 6|7 on the latent scale (default: "
            "equal widths of one noise sd, centred on 4, the scale's middle)"
        ),
    )
    frame_step: int = Field(
        default=8,
        ge=1,
        description=(
            "simulated sessions show every n-th frame of each clip, flipped at once without real-time "
            "waits (default 8: 4-8 frames per second of a 30-60 fps clip, which keeps a 240-answer "
            "session of 640x480 clips within ~30 s on software OpenGL); 1 shows every frame"
        ),
    )

    @model_validator(mode="after")
    def _check(self) -> RatingModel:
        t = self.thresholds
        if len(t) != 6:
            raise ValueError(f"thresholds: {len(t)} cut points; a 7-point scale needs 6")
        for i in range(1, len(t)):
            if not t[i] > t[i - 1]:
                raise ValueError(f"thresholds must be increasing: {t[i - 1]:g} then {t[i]:g}")
        for q, per in self.weights.items():
            for name, w in per.items():
                if name not in PROPERTY_NAMES:
                    raise ValueError(
                        f"weights.{q}.{name}: the observer cannot measure {name!r} "
                        f"(it measures {', '.join(PROPERTY_NAMES)})"
                    )
                if w != w:
                    raise ValueError(f"weights.{q}.{name} is NaN")
        return self

    def properties_used(self) -> tuple[str, ...]:
        """Every property some question weighs, in :data:`PROPERTY_NAMES` order."""
        used = {k for per in self.weights.values() for k in per}
        return tuple(p for p in PROPERTY_NAMES if p in used)


class SimulationConfig(BaseModel):
    """The ``[simulation]`` table: simulated participants of both experiments."""

    model_config = _STRICT

    participants: int = Field(default=18, ge=1, description="experiment-1 participants (the paper: 18)")
    female: int = Field(default=7, ge=0, description="of them female (the paper: 7 female, 11 male)")
    refined_participants: int = Field(
        default=14, ge=1, description="experiment-2 participants, drawn from experiment 1 (the paper: 14)"
    )
    refined_female: int = Field(default=6, ge=0, description="of them female (the paper: 6 female, 8 male)")
    age_range: tuple[int, int] = Field(
        default=(19, 30), description="ages drawn uniformly (the paper: 19 to 30)"
    )
    window_participants: int | None = Field(
        default=None,
        ge=0,
        description=(
            "simulated participants of each experiment whose session goes through the real PsychoPy "
            "window (the others run the same trial loop, schedule and response store headless, in "
            "milliseconds); default: one per group, so every run proves the experiment end to end; "
            "0: none (no display needed)"
        ),
    )
    model: RatingModel = Field(
        default_factory=RatingModel, description="the model observer (its rating model)"
    )

    @model_validator(mode="after")
    def _counts(self) -> SimulationConfig:
        if self.female > self.participants:
            raise ValueError(f"female = {self.female} exceeds participants = {self.participants}")
        if self.refined_female > self.refined_participants:
            raise ValueError(
                f"refined_female = {self.refined_female} exceeds "
                f"refined_participants = {self.refined_participants}"
            )
        if self.refined_participants > self.participants:
            raise ValueError("refined_participants exceeds participants (they are drawn from experiment 1)")
        if self.refined_female > self.female:
            raise ValueError("refined_female exceeds female (they are drawn from experiment 1)")
        if self.age_range[0] > self.age_range[1]:
            raise ValueError(f"age_range {self.age_range} is empty")
        return self
