"""Everything a session needs that can fail, checked before any window opens (plain Python).

:func:`prepare_session` reads the protocol and the clip manifest, finds every
clip the experiment shows (missing clips or files are an error here, not
halfway through), checks the participant's id and details, builds the
schedule and opens the response store (which refuses an existing session
unless resuming).  Only then does the CLI import psychopy.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from common.errors import ToonfaceError
from data_schema.clips import load_clip_manifest
from data_schema.study import StudyConfig, StudyProtocol
from study.config import load_study_config
from study.design import Experiment, Schedule, build_schedule, check_participant_id, find_clips
from study.store import ResponseStore, response_path

SEXES = ("female", "male", "other")


@dataclass
class PreparedSession:
    protocol: StudyProtocol
    schedule: Schedule
    store: ResponseStore
    fields: dict  # the ParticipantInfo fields (that class lives with psychopy in study.experiment)


def default_session(experiment: Experiment) -> int:
    """Experiment 1 is session 1 of a participant, experiment 2 (refined) session 2."""
    return 1 if experiment == "unrefined" else 2


def counterbalanced_group(dataset: Path, config: StudyConfig, session: int, own: Path | None = None) -> int:
    """Next group in rotation: 1 + (other sessions already in the dataset) mod (number of groups).

    ``own`` (the participant's own, still empty, session file) is not counted, so a
    session resumed before its first answer keeps the group it started with.
    """
    folder = dataset / "data"
    files = (
        folder.glob(f"study-{config.name}_subject-*_session-{session}_data.csv") if folder.is_dir() else []
    )
    n = sum(1 for f in files if own is None or f.resolve() != own.resolve())
    return 1 + n % len(config.emotion_order)


def existing_group(path: Path) -> int | None:
    """The group recorded in an existing session file (for --resume without --group)."""
    import csv

    try:
        with path.open(encoding="utf-8", newline="") as fh:
            for row in csv.DictReader(fh):
                return int(row["group"])
    except (OSError, KeyError, ValueError):
        return None
    return None


def prepare_session(
    protocol_path: str | Path,
    clips_path: str | Path,
    out: str | Path,
    participant: str,
    sex: str,
    age: int | None,
    group: int | None = None,
    experiment: Experiment = "unrefined",
    exp1_participant: str | None = None,
    session: int | None = None,
    resume: bool = False,
) -> PreparedSession:
    """Validate everything and open the store; raise ToonfaceError on any bad input."""
    protocol = load_study_config(protocol_path)
    config = protocol.study
    check_participant_id(participant)
    exp1 = check_participant_id(exp1_participant or participant)
    if sex not in SEXES:
        raise ToonfaceError(f"sex must be one of {', '.join(SEXES)}, not {sex!r}")
    if age is not None and not 0 <= age <= 130:
        raise ToonfaceError(f"age {age} is not a plausible age in years")
    if experiment not in ("unrefined", "refined"):
        raise ToonfaceError(f"experiment must be 'unrefined' or 'refined', not {experiment!r}")
    manifest, base = load_clip_manifest(clips_path, check_files=True)
    clips = find_clips(config, manifest, base, experiment, clips_path)
    out = Path(out)
    session = session or default_session(experiment)
    if session < 1:
        raise ToonfaceError(f"session must be >= 1, not {session}")
    path = response_path(out, config.name, participant, session)
    if group is None:
        group = existing_group(path) if resume and path.exists() else None
        group = group or counterbalanced_group(out, config, session, own=path)
    schedule = build_schedule(config, clips, participant, group, experiment)
    store = ResponseStore(out, config.name, participant, session, resume=resume)
    fields = dict(
        participant=participant,
        sex=sex,
        age=age,
        group=group,
        experiment=experiment,
        exp1_participant=exp1,
        session=session,
    )
    return PreparedSession(protocol=protocol, schedule=schedule, store=store, fields=fields)
