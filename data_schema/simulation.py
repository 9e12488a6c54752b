"""The schema of the ``[simulation]`` table: simulated participants and their rating model.

Part of the study config (:mod:`data_schema.study`).
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from common.errors import ToonfaceError
from data_schema.names import CONDITIONS, Condition, Emotion, QuestionId

__all__ = ["RatingModel", "SimulationConfig"]

_STRICT = ConfigDict(extra="forbid")


def _default_means() -> dict[str, dict[str, dict[str, float]]]:
    """Mean rating per condition x emotion x question of the simulated participants.

    Sources, all from the paper's section "Perceptual Tests" / "Experiment 2":

    - ``appealing``: the reported means, artist 5.25, mocap 4.49, distance 4.2,
      SAX 3.55, HMM 3.67; "no other main effects or interactions", so equal
      for both emotions.  Refined: "rated equally high on appeal as the
      motion-capture animations" -> 4.49.
    - ``expressive`` (not reported as numbers; values chosen to follow the
      rankings): artist highest; mocap and synthesized similar, HMM above
      distance; anger above happiness; angry HMM as high as artist; happy
      artist and mocap above the synthesized.  Refined: angry HMM-refined
      like artist, happy distance-refined above the unrefined clips.
    - ``cartoony`` (rankings only): artist highest; angry HMM as cartoony as
      artist; happy artist above all.  Refined: angry HMM-refined as cartoony
      as artist, happy refined below artist, no gain over unrefined.
    - ``message`` (rankings only): artist and mocap above the synthesized;
      anger above happiness; angry mocap, distance and HMM similar; happy
      synthesized lowest.  Refined: like mocap and above the unrefined;
      happy distance-refined like artist.
    """
    e, a, c, m = "expressive", "appealing", "cartoony", "message"
    appeal = {"artist": 5.25, "mocap": 4.49, "distance": 4.2, "sax": 3.55, "hmm": 3.67}
    appeal |= {"distance-refined": 4.49, "hmm-refined": 4.49}
    anger = {
        "artist": {e: 5.9, c: 5.6, m: 5.7},
        "mocap": {e: 4.3, c: 3.4, m: 5.0},
        "distance": {e: 4.0, c: 3.6, m: 4.9},
        "sax": {e: 4.2, c: 3.7, m: 4.3},
        "hmm": {e: 5.7, c: 5.4, m: 4.9},
        "distance-refined": {e: 4.3, c: 3.9, m: 5.1},
        "hmm-refined": {e: 5.8, c: 5.5, m: 5.1},
    }
    happiness = {
        "artist": {e: 5.5, c: 5.7, m: 5.4},
        "mocap": {e: 4.9, c: 3.3, m: 4.9},
        "distance": {e: 3.6, c: 3.7, m: 3.7},
        "sax": {e: 3.5, c: 3.5, m: 3.4},
        "hmm": {e: 3.8, c: 3.9, m: 3.6},
        "distance-refined": {e: 4.6, c: 3.8, m: 5.3},
        "hmm-refined": {e: 4.1, c: 3.9, m: 4.6},
    }
    out: dict[str, dict[str, dict[str, float]]] = {}
    for cond in CONDITIONS:
        out[cond] = {
            "anger": anger[cond] | {a: appeal[cond]},
            "happiness": happiness[cond] | {a: appeal[cond]},
        }
    return out


class RatingModel(BaseModel):
    """How a simulated participant rates a clip.

    rating = clip(round(mean[condition][emotion][question] + u_p + v_pcq + e), 1, 7),
    with u_p ~ N(0, participant_sd) once per participant (a random intercept),
    v_pcq ~ N(0, participant_condition_sd) once per participant, condition and
    question (people disagree on which animation type they prefer)
    and e ~ N(0, noise_sd) per answer, all drawn from the participant's seed.
    """

    model_config = _STRICT

    means: dict[Condition, dict[Emotion, dict[QuestionId, float]]] = Field(
        default_factory=_default_means,
        description=(
            "mean rating per condition x emotion x question; defaults follow the paper (see _default_means)"
        ),
    )
    participant_sd: float = Field(default=0.6, ge=0, description="sd of the random participant intercept")
    participant_condition_sd: float = Field(
        default=0.6,
        ge=0,
        description=(
            "sd of a random participant x condition x question deviation; 0.6 brings the appeal "
            "F(4, 64) of 18 simulated participants near the paper's 21.6 (without it, F is ~150)"
        ),
    )
    noise_sd: float = Field(default=0.8, ge=0, description="sd of the per-answer noise")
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
    def _in_scale(self) -> RatingModel:
        for cond, per_emotion in self.means.items():
            for emo, per_q in per_emotion.items():
                for q, mu in per_q.items():
                    if not 1.0 <= mu <= 7.0:
                        raise ValueError(f"means.{cond}.{emo}.{q} = {mu} is outside the 1..7 scale")
        return self

    def mean(self, condition: str, emotion: str, question: str) -> float:
        """The model's mean rating of one cell; ToonfaceError if the model lacks it."""
        try:
            return self.means[condition][emotion][question]  # type: ignore[index]
        except KeyError:
            raise ToonfaceError(
                f"rating model has no mean for condition {condition!r}, "
                f"emotion {emotion!r}, question {question!r}"
            ) from None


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
    model: RatingModel = Field(default_factory=RatingModel, description="the rating model")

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
