"""The trial schedule of the rating experiment (plain Python, no psychopy).

From the ``[study]`` config, the clip manifest and a participant's id, group
and the study seed, :func:`build_schedule` gives the full, ordered trial list
of one session, as the paper's section "Perceptual Tests" describes it:

- blocks ``1 .. E`` (E = number of emotions) show one emotion's clips each,
  in the group's ``emotion_order`` (group 1: anger first, group 2: happiness
  first), muted; after each clip the questions of that block (the paper:
  expressive, appealing, cartoony);
- block ``E + 1`` shows every clip, with audio; one question (the paper:
  conveying the message);
- every block shows each of its clips ``repetitions`` times in random order.

Experiment 1 ("unrefined") shows conditions x emotions x examples; experiment
2 ("refined") only the ``refined_clips``, in the same blocks.

Randomization (the paper says only "random order with three repetitions"):
each repetition within a block is its own random permutation of the block's
clips, so every clip is seen once before any is seen again, and the same clip
never plays twice in a row across a repetition boundary.  The order depends on
the seed, the experiment and the participant id only, so a resumed session
gets the same schedule and two participants get different ones.
"""

from __future__ import annotations

import csv
import random
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from common.atomic import atomic_write
from common.errors import ToonfaceError
from data_schema.clips import ClipEntry, ClipManifest
from data_schema.study import StudyConfig

Experiment = Literal["unrefined", "refined"]
PARTICIPANT_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9-]*$"

CONDITIONS_CSV_COLUMNS: tuple[str, ...] = (
    "trial",
    "block",
    "repetition",
    "clip_id",
    "condition",
    "emotion",
    "example",
    "clip_path",
    "audio",
    "questions",
)


@dataclass(frozen=True)
class Trial:
    """One clip presentation and the questions asked after it."""

    trial: int  # 1-based index within the session
    block: int  # 1-based, in viewing order
    repetition: int  # 1-based
    clip: ClipEntry
    clip_path: Path
    audio: bool  # play the clip's sound (block in audio_blocks)
    questions: tuple[str, ...]  # question ids, asked in this order

    @property
    def clip_id(self) -> str:
        return self.clip.clip_id

    @property
    def condition(self) -> str:
        return self.clip.condition

    @property
    def emotion(self) -> str:
        return self.clip.emotion

    @property
    def example(self) -> int:
        return self.clip.example


@dataclass(frozen=True)
class Schedule:
    """A participant's whole session: the ordered trials and the answers they ask for."""

    participant: str
    group: int
    experiment: Experiment
    seed: int
    trials: tuple[Trial, ...]

    @property
    def answers(self) -> tuple[tuple[int, str], ...]:
        """Every planned answer as (trial, question), in the order they are asked."""
        return tuple((t.trial, q) for t in self.trials for q in t.questions)

    @property
    def n_answers(self) -> int:
        return sum(len(t.questions) for t in self.trials)


def check_participant_id(participant: str) -> str:
    """Return the id if it is letters, digits and dashes (no path can be smuggled in)."""
    if not isinstance(participant, str) or not re.fullmatch(PARTICIPANT_PATTERN, participant):
        raise ToonfaceError(
            f"participant id {participant!r} must be letters, digits and dashes, "
            "starting with a letter or digit"
        )
    if len(participant) > 64:
        raise ToonfaceError(f"participant id {participant!r} is longer than 64 characters")
    return participant


def expected_answers(config: StudyConfig, experiment: Experiment = "unrefined") -> int:
    """Number of answers a session asks for, from the config alone (no manifest).

    For the paper's experiment 1: 2 blocks x 30 trials x 3 questions + 60 trials x 1 = 240.
    """
    per_emotion = _cells_per_emotion(config, experiment)
    total = 0
    for b in range(1, config.n_blocks + 1):
        nq = sum(b in q.blocks for q in config.questions)
        if b <= len(config.emotions):
            n_clips = per_emotion[config.emotion_order[0][b - 1]]
        else:
            n_clips = sum(per_emotion.values())
        total += n_clips * config.repetitions * nq
    return total


def _cells_per_emotion(config: StudyConfig, experiment: Experiment) -> dict[str, int]:
    if experiment == "unrefined":
        return {e: len(config.conditions) * config.examples for e in config.emotions}
    return {e: sum(c.emotion == e for c in config.refined_clips) for e in config.emotions}


def _wanted_cells(config: StudyConfig, experiment: Experiment) -> list[tuple[str, str, int]]:
    if experiment == "unrefined":
        return [
            (c, e, x)
            for e in config.emotions
            for c in config.conditions
            for x in range(1, config.examples + 1)
        ]
    if experiment == "refined":
        return [
            (c.condition, c.emotion, c.example) for c in config.refined_clips if c.emotion in config.emotions
        ]
    raise ToonfaceError(f"experiment must be 'unrefined' or 'refined', not {experiment!r}")


def find_clips(
    config: StudyConfig,
    manifest: ClipManifest,
    base: Path,
    experiment: Experiment = "unrefined",
    manifest_path: str | Path = "<clip manifest>",
) -> dict[tuple[str, str, int], tuple[ClipEntry, Path]]:
    """Find every (condition, emotion, example) the experiment needs in the clip manifest.

    Raises ToonfaceError naming the first missing cell or file, before any window opens.
    """
    index: dict[tuple[str, str, int], ClipEntry] = {}
    for clip in manifest.clips:
        key = (clip.condition, clip.emotion, clip.example)
        if key in index:
            raise ToonfaceError(
                f"clips {index[key].clip_id!r} and {clip.clip_id!r} are both "
                f"{key[0]}/{key[1]}/example {key[2]}",
                path=manifest_path,
            )
        index[key] = clip
    found = {}
    for key in _wanted_cells(config, experiment):
        if key not in index:
            raise ToonfaceError(
                f"no clip for condition {key[0]!r}, emotion {key[1]!r}, example {key[2]} "
                f"(needed by the {experiment} experiment)",
                path=manifest_path,
            )
        clip = index[key]
        path = Path(clip.path) if Path(clip.path).is_absolute() else base / clip.path
        if not path.is_file():
            raise ToonfaceError(f"clip {clip.clip_id!r}: file {path} does not exist", path=manifest_path)
        found[key] = (clip, path)
    return found


def participant_rng(seed: int, experiment: str, participant: str, purpose: str = "schedule") -> random.Random:
    """A random generator that depends only on (seed, experiment, participant, purpose).

    String seeds are hashed with SHA-512 by :class:`random.Random`, so this is
    stable across processes and Python runs (unlike ``hash()``).
    """
    return random.Random(f"toonface:{purpose}:{seed}:{experiment}:{participant}")


def _block_order(keys: list, repetitions: int, rng: random.Random) -> list[tuple[int, object]]:
    order: list[tuple[int, object]] = []
    for rep in range(1, repetitions + 1):
        perm = list(keys)
        rng.shuffle(perm)
        if order and len(perm) > 1 and perm[0] == order[-1][1]:
            j = rng.randrange(1, len(perm))
            perm[0], perm[j] = perm[j], perm[0]
        order.extend((rep, k) for k in perm)
    return order


def build_schedule(
    config: StudyConfig,
    clips: dict[tuple[str, str, int], tuple[ClipEntry, Path]],
    participant: str,
    group: int,
    experiment: Experiment = "unrefined",
) -> Schedule:
    """The full, ordered trial list of one participant's session.

    Parameters
    ----------
    config
        The ``[study]`` table.
    clips
        What :func:`find_clips` returned for this experiment.
    participant
        Participant id (letters, digits, dashes).
    group
        1-based group; selects ``config.emotion_order[group - 1]``.
    experiment
        ``"unrefined"`` (experiment 1) or ``"refined"`` (experiment 2).
    """
    check_participant_id(participant)
    if not 1 <= group <= len(config.emotion_order):
        raise ToonfaceError(f"group must be 1..{len(config.emotion_order)} (emotion_order), not {group}")
    seed = config.resolved_seed()
    rng = participant_rng(seed, experiment, participant)
    cells = _wanted_cells(config, experiment)
    missing = [k for k in cells if k not in clips]
    if missing:
        raise ToonfaceError(f"no clip for {missing[0]} in the clips given to the schedule")
    blocks: list[list[tuple[str, str, int]]] = [
        [k for k in cells if k[1] == emotion] for emotion in config.emotion_order[group - 1]
    ]
    blocks.append(list(cells))
    trials: list[Trial] = []
    for b, keys in enumerate(blocks, start=1):
        questions = tuple(q.id for q in config.questions if b in q.blocks)
        for rep, key in _block_order(keys, config.repetitions, rng):
            clip, path = clips[key]  # type: ignore[index]
            trials.append(
                Trial(
                    trial=len(trials) + 1,
                    block=b,
                    repetition=rep,
                    clip=clip,
                    clip_path=path,
                    audio=b in config.audio_blocks,
                    questions=questions,
                )
            )
    return Schedule(
        participant=participant, group=group, experiment=experiment, seed=seed, trials=tuple(trials)
    )


def write_conditions_csv(schedule: Schedule, path: str | Path) -> Path:
    """Write the schedule as a PsychoPy conditions file (one row per trial; ``questions`` ';'-joined)."""
    path = Path(path)
    with atomic_write(path, "w") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(CONDITIONS_CSV_COLUMNS)
        for t in schedule.trials:
            writer.writerow(
                [
                    t.trial,
                    t.block,
                    t.repetition,
                    t.clip_id,
                    t.condition,
                    t.emotion,
                    t.example,
                    str(t.clip_path),
                    int(t.audio),
                    ";".join(t.questions),
                ]
            )
    return path
