"""The study part of the protocol config: the ``[study]`` and ``[simulation]`` tables.

The protocol engineer embeds these two tables in the whole protocol TOML
(other tables are validated there).  Every default is the paper's protocol
(Ruhland, Prasad & McDonnell 2017, section "Perceptual Tests"); where the
paper is silent the default is what a PsychoPy lab would use, and says so.

Example (all keys optional; shown with their defaults, abridged)::

    [study]
    name = "toonface"
    conditions = ["artist", "mocap", "distance", "sax", "hmm"]
    emotions = ["anger", "happiness"]
    examples = 2
    repetitions = 3
    emotion_order = [["anger", "happiness"], ["happiness", "anger"]]
    audio_blocks = [3]
    fixation_duration = 0.5
    practice_trial = true
    fullscreen = true

    [[study.refined_clips]]
    condition = "distance-refined"
    emotion = "anger"
    example = 1

    [[study.questions]]
    id = "expressive"
    text = "How expressive was the virtual character in portraying the emotion?"
    low = "not expressive at all"
    high = "extremely expressive"
    blocks = [1, 2]

    [simulation]
    participants = 18
    female = 7
    refined_participants = 14
    refined_female = 6

    [simulation.model]
    participant_sd = 0.6
    noise_sd = 0.8
    frame_step = 8
    [simulation.model.means.artist.anger]
    expressive = 5.9
    appealing = 5.25
    cartoony = 5.6
    message = 5.6

Blocks are numbered in the order a participant sees them: blocks
``1 .. len(emotions)`` show one emotion each (in the group's
``emotion_order``), the last block ``len(emotions) + 1`` shows every clip.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from stylize.errors import ToonfaceError

UNREFINED_CONDITIONS: tuple[str, ...] = ("artist", "mocap", "distance", "sax", "hmm")
REFINED_CONDITIONS: tuple[str, ...] = ("distance-refined", "hmm-refined")
CONDITIONS: tuple[str, ...] = UNREFINED_CONDITIONS + REFINED_CONDITIONS
EMOTIONS: tuple[str, ...] = ("anger", "happiness")
QUESTION_IDS: tuple[str, ...] = ("expressive", "appealing", "cartoony", "message")

Condition = Literal["artist", "mocap", "distance", "sax", "hmm", "distance-refined", "hmm-refined"]
Emotion = Literal["anger", "happiness"]
QuestionId = Literal["expressive", "appealing", "cartoony", "message"]

_STRICT = ConfigDict(extra="forbid")


class Question(BaseModel):
    """One 7-point Likert question, worded as in the paper."""

    model_config = _STRICT

    id: QuestionId = Field(description="question id, the `question` column of the response table")
    text: str = Field(min_length=1, description="the question shown above the scale, as the paper words it")
    low: str = Field(min_length=1, description="anchor of rating 1 (the paper: 'not ... at all')")
    high: str = Field(min_length=1, description="anchor of rating 7 (the paper: 'extremely ...')")
    blocks: list[int] = Field(
        min_length=1,
        description="blocks (1-based, in viewing order) after whose clips this question is asked",
    )


def _paper_questions() -> list[Question]:
    """The four questions of the paper, section "Perceptual Tests"."""
    return [
        Question(
            id="expressive",
            text="How expressive was the virtual character in portraying the emotion?",
            low="not expressive at all",
            high="extremely expressive",
            blocks=[1, 2],
        ),
        Question(
            id="appealing",
            text="How appealing did you find the virtual character's motion?",
            low="not appealing at all",
            high="extremely appealing",
            blocks=[1, 2],
        ),
        Question(
            id="cartoony",
            text="How cartoony did you find the virtual character's motion?",
            low="not cartoony at all",
            high="extremely cartoony",
            blocks=[1, 2],
        ),
        Question(
            id="message",
            text="How good was the facial expression at conveying the message?",
            low="not good at all",
            high="extremely good",
            blocks=[3],
        ),
    ]


class RefinedClip(BaseModel):
    """One clip of experiment 2 (refined), found in the clip manifest by these three fields."""

    model_config = _STRICT

    condition: Condition = Field(description="condition id of the clip, e.g. 'hmm-refined'")
    emotion: Emotion = Field(description="emotion the clip portrays")
    example: int = Field(
        ge=1, description="example number (1-based) among clips of this condition and emotion"
    )


def _paper_refined_clips() -> list[RefinedClip]:
    """The paper's five refined clips (section "Experiment 2: Refined")."""
    return [
        RefinedClip(condition="distance-refined", emotion="anger", example=1),
        RefinedClip(condition="hmm-refined", emotion="anger", example=1),
        RefinedClip(condition="hmm-refined", emotion="anger", example=2),
        RefinedClip(condition="distance-refined", emotion="happiness", example=1),
        RefinedClip(condition="hmm-refined", emotion="happiness", example=1),
    ]


class PlayerOptions(BaseModel):
    """How clips are put on the screen."""

    model_config = _STRICT

    backend: Literal["frames"] = Field(
        default="frames",
        description=(
            "'frames' (the only player): decode the clip with ffmpeg before the trial and flip each frame "
            "as an ImageStim texture at the clip's fps, audio through psychopy.sound; tests prove the "
            "frames reach the screen. MovieStim is not offered: it had a black-frame regression "
            "(psychopy issue 7567) and decodes in real time, so it cannot skip frames for simulation"
        ),
    )
    window_size: tuple[int, int] = Field(
        default=(1024, 768), description="window size in pixels when not fullscreen (tests use tiny windows)"
    )
    screen: int = Field(default=0, ge=0, description="screen number of the participant's monitor")
    background: tuple[float, float, float] = Field(
        default=(-0.2, -0.2, -0.2), description="window colour in PsychoPy rgb units (-1..1); mid-dark grey"
    )
    clip_height: float = Field(
        default=0.7, gt=0, le=1, description="clip height as a fraction of the window height (aspect kept)"
    )
    volume: float = Field(default=1.0, ge=0, le=1, description="audio volume in blocks with sound")


class StudyConfig(BaseModel):
    """The ``[study]`` table: the rating experiment of the paper, every choice a parameter."""

    model_config = _STRICT

    name: str = Field(
        default="toonface",
        pattern=r"^[A-Za-z0-9]+$",
        description="study name, the `study-<name>` key of psych-DS file names (letters and digits)",
    )
    seed: int | None = Field(
        default=None,
        description="seed of every random order; if absent, the protocol TOML's top-level `seed`, else 0",
    )
    conditions: list[Condition] = Field(
        default_factory=lambda: list(UNREFINED_CONDITIONS),
        min_length=1,
        description="animation types of experiment 1 (the paper: artist, mocap, distance, sax, hmm)",
    )
    refined_clips: list[RefinedClip] = Field(
        default_factory=_paper_refined_clips,
        min_length=1,
        description="clips of experiment 2 as (condition, emotion, example); default: the paper's five",
    )
    emotions: list[Emotion] = Field(
        default_factory=lambda: list(EMOTIONS), min_length=1, description="emotions, one muted block each"
    )
    examples: int = Field(default=2, ge=1, description="examples per condition and emotion (the paper: 2)")
    repetitions: int = Field(
        default=3, ge=1, description="repetitions of each clip in every block (the paper: 3)"
    )
    emotion_order: list[list[Emotion]] = Field(
        default_factory=lambda: [["anger", "happiness"], ["happiness", "anger"]],
        min_length=1,
        description=(
            "per group (group 1 = first entry), the order of the one-emotion blocks; "
            "the paper: group 1 sees anger first, group 2 happiness first"
        ),
    )
    questions: list[Question] = Field(
        default_factory=_paper_questions,
        min_length=1,
        description="questions, asked one at a time in this order",
    )
    audio_blocks: list[int] = Field(
        default_factory=lambda: [3],
        description="blocks played with sound (the paper: block 3 only; blocks 1-2 muted)",
    )
    fixation_duration: float = Field(
        default=0.5, ge=0, le=10, description="seconds of fixation cross before each clip (paper silent)"
    )
    break_between_blocks: bool = Field(
        default=True, description="show a self-paced break screen between blocks (paper silent)"
    )
    practice_trial: bool = Field(
        default=True, description="one practice trial (not recorded) before block 1 (paper silent)"
    )
    fullscreen: bool = Field(
        default=True, description="fullscreen window for participants (tests run windowed)"
    )
    player: PlayerOptions = Field(default_factory=PlayerOptions, description="clip playback options")

    @property
    def n_blocks(self) -> int:
        """One muted block per emotion plus the final block of all clips."""
        return len(self.emotions) + 1

    def resolved_seed(self) -> int:
        """The study seed (0 if neither the table nor the protocol gave one)."""
        return 0 if self.seed is None else self.seed

    @model_validator(mode="after")
    def _consistent(self) -> StudyConfig:
        if len(set(self.conditions)) != len(self.conditions):
            raise ValueError("conditions: an animation type is listed twice")
        if len(set(self.emotions)) != len(self.emotions):
            raise ValueError("emotions: an emotion is listed twice")
        for g, order in enumerate(self.emotion_order, start=1):
            if sorted(order) != sorted(self.emotions):
                raise ValueError(
                    f"emotion_order: group {g} lists {order}, not a permutation of {self.emotions}"
                )
        ids = [q.id for q in self.questions]
        if len(set(ids)) != len(ids):
            raise ValueError("questions: a question id is listed twice")
        blocks = range(1, self.n_blocks + 1)
        for q in self.questions:
            bad = [b for b in q.blocks if b not in blocks]
            if bad:
                raise ValueError(
                    f"questions: {q.id!r} asks in block {bad[0]}, but blocks are 1..{self.n_blocks}"
                )
        for b in blocks:
            if not any(b in q.blocks for q in self.questions):
                raise ValueError(f"questions: block {b} asks no question")
        bad_audio = [b for b in self.audio_blocks if b not in blocks]
        if bad_audio:
            raise ValueError(
                f"audio_blocks: block {bad_audio[0]} does not exist (blocks are 1..{self.n_blocks})"
            )
        keys = [(c.condition, c.emotion, c.example) for c in self.refined_clips]
        if len(set(keys)) != len(keys):
            raise ValueError("refined_clips: a clip is listed twice")
        return self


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


class StudyProtocol(BaseModel):
    """The two tables this package owns, as read from one protocol TOML."""

    model_config = _STRICT

    study: StudyConfig = Field(default_factory=StudyConfig, description="the `[study]` table")
    simulation: SimulationConfig = Field(
        default_factory=SimulationConfig, description="the `[simulation]` table"
    )


def _read_toml(path: Path) -> dict:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ToonfaceError("config file not found", path=path) from None
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ToonfaceError(f"not a valid TOML file ({exc})", path=path) from None


def _validation_message(exc: ValidationError, table: str) -> str:
    err = exc.errors()[0]
    where = ".".join(str(p) for p in err["loc"])
    where = f"[{table}] {where}" if where else f"[{table}]"
    return f"{where}: {err['msg']}"


def study_protocol_from_dict(raw: dict, source: str | Path = "<protocol>") -> StudyProtocol:
    """Validate the ``study`` and ``simulation`` tables of an already parsed protocol dict.

    For the protocol engineer, who parses the whole TOML once.  Other tables are ignored.
    """
    out = {}
    for table in ("study", "simulation"):
        value = raw.get(table, {})
        if not isinstance(value, dict):
            raise ToonfaceError(f"[{table}] must be a table", path=source)
        out[table] = value
    try:
        study = StudyConfig.model_validate(out["study"])
    except ValidationError as exc:
        raise ToonfaceError(_validation_message(exc, "study"), path=source) from None
    try:
        simulation = SimulationConfig.model_validate(out["simulation"])
    except ValidationError as exc:
        raise ToonfaceError(_validation_message(exc, "simulation"), path=source) from None
    if study.seed is None:
        top = raw.get("seed", 0)
        if not isinstance(top, int) or isinstance(top, bool):
            raise ToonfaceError(f"top-level seed must be an integer, not {top!r}", path=source)
        study = study.model_copy(update={"seed": top})
    return StudyProtocol(study=study, simulation=simulation)


def load_study_config(path: str | Path) -> StudyProtocol:
    """Read the ``[study]`` and ``[simulation]`` tables of a protocol TOML.

    Parameters
    ----------
    path
        The protocol TOML.  Missing tables take the paper's defaults; unknown
        keys or impossible values in these two tables raise ToonfaceError.

    Returns
    -------
    StudyProtocol
        ``.study`` (StudyConfig) and ``.simulation`` (SimulationConfig).
    """
    path = Path(path)
    return study_protocol_from_dict(_read_toml(path), path)


def load_rating_model(path: str | Path) -> RatingModel:
    """Read a rating model TOML (``--model ratings.toml``).

    The file is either a protocol-style TOML with ``[simulation.model]`` or a
    bare model (``participant_sd``, ``noise_sd``, ``frame_step``, ``[means...]``
    at the top level).
    """
    path = Path(path)
    raw = _read_toml(path)
    if "simulation" in raw:
        sim = raw["simulation"]
        raw = sim.get("model", {}) if isinstance(sim, dict) else sim
        table = "simulation.model"
    else:
        table = "model"
    try:
        return RatingModel.model_validate(raw)
    except ValidationError as exc:
        raise ToonfaceError(_validation_message(exc, table), path=path) from None
