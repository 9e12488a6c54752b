"""What a model observer sees of each clip: ``clips/properties.json`` (:mod:`data_schema.clip_properties`).

For every clip of a clip manifest, from its take (the stimulus manifest
names it) on the stylized channels, and from its rendered frames:

- ``style_distance`` to the artist library (:func:`stylize.style.style_distance`);
- ``rms_to_mocap``: RMS per frame against the take of the mocap clip of the
  same emotion and example (a refined clip: of the example it was polished
  from); null for the artist clips, which were not made from a performance;
- ``log_jitter``: log10 of the RMS second difference per frame (as
  :func:`stylize.evaluate.jitter`, pooled over channels);
- ``range``: mean channel range; ``lr_asymmetry``: mean ``max|L - R|`` over
  the left/right pairs (:func:`stylize.couple.auto_groups`);
- ``holds``: the ``hold`` fraction of the key intervals (:mod:`stylize.style`);
- ``motion_energy``: mean absolute grey change between consecutive frames of
  the MP4, decoded at 80x60 (``frames=False`` leaves it out).

Which channels are stylized is the protocol's ``[channels]`` table; mouth and
jaw come from the mocap in every clip, so they would only dilute the
differences.  ``toonface study properties`` is the command;
``protocol/study_stage.py`` runs it before the simulated participants.
Tested in ``tests/test_study_observer_protocol.py``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from common.atomic import atomic_write
from common.cli import Parser
from common.errors import ToonfaceError
from curves.model import Take
from curves.takes import split_channels
from data_schema.clip_properties import ClipProperties, PropertiesFile
from data_schema.clips import load_clip_manifest
from data_schema.stimuli import load_stimuli, resolve

__all__ = ["clip_seconds", "main", "measure_clip", "measure_clips", "motion_energy"]

ENERGY_SIZE = (80, 60)


def _sampled(take: Take, channels: Sequence[str], seconds: np.ndarray) -> dict[str, np.ndarray]:
    """The curves at the clip's frame times (``seconds`` from the take's start): what is on screen."""
    frames = take.start + seconds * take.fps
    return {c: take.curves[c].evaluate(frames) for c in channels}


def clip_seconds(frames: int, fps: float) -> np.ndarray:
    """The times of a clip's frames, in seconds from its start."""
    return np.arange(frames, dtype=float) / fps


def motion_energy(path: Path) -> float:
    """Mean absolute grey-level change between consecutive frames of a clip (0..1)."""
    from study.clipdecode import decode_frames

    frames = decode_frames(path, *ENERGY_SIZE).astype(np.float32).mean(axis=3) / 255.0
    if len(frames) < 2:
        return 0.0
    return float(np.mean(np.abs(np.diff(frames, axis=0))))


def measure_clip(
    take: Take,
    channels: Sequence[str],
    library: object,
    mocap: Take | None,
    seconds: np.ndarray | None = None,
) -> dict[str, float | None]:
    """Every curve property of one clip (module docstring); ``library`` is its :class:`StyleFeatures`.

    ``seconds``: the clip's frame times (default: every frame of the take);
    curves are sampled there, so jitter is per frame of the clip as shown.
    """
    from stylize.couple import auto_groups
    from stylize.style import style_distance, style_features

    chans = [c for c in channels if c in take.curves and len(take.curves[c])]
    if not chans:
        raise ToonfaceError("the clip's take has none of the stylized channels")
    if seconds is None:
        seconds = clip_seconds(round(take.end - take.start) + 1, take.fps)
    v = _sampled(take, chans, seconds)
    d2 = np.concatenate([np.diff(x, 2) for x in v.values() if x.size >= 3] or [np.zeros(1)])
    pairs = [p for p in auto_groups(chans) if len(p) == 2]
    feats = style_features([take], chans)
    rms = None
    if mocap is not None:
        m = _sampled(mocap, [c for c in chans if c in mocap.curves], seconds)
        diffs = [v[c] - m[c] for c in m]
        sq = np.concatenate(diffs) if diffs else np.zeros(1)
        rms = float(np.sqrt(np.mean(sq * sq)))
    return {
        "style_distance": style_distance(feats, library)[0],  # type: ignore[arg-type]
        "rms_to_mocap": rms,
        "log_jitter": float(np.log10(np.sqrt(np.mean(d2 * d2)) + 1e-9)),
        "range": float(np.mean([np.ptp(x) for x in v.values()])),
        "lr_asymmetry": float(np.mean([np.max(np.abs(v[a] - v[b])) for a, b in pairs])) if pairs else 0.0,
        "holds": feats.fraction("hold") or 0.0,
    }


def measure_clips(
    stimuli: str | Path,
    clips: str | Path,
    stylized: Sequence[str],
    from_mocap: Sequence[str] = (),
    unlisted: str = "mocap",
    library: Sequence[Take] | None = None,
    library_name: str = "",
    frames: bool = True,
) -> PropertiesFile:
    """The properties of every clip of the clip manifest ``clips`` (takes from the stimulus manifest).

    ``library``: the artist takes the style distance is measured against
    (default: the default library, the Noto faces).
    """
    from curves.formats import read_take
    from stylize.style import style_features

    stim, stim_base = load_stimuli(stimuli)
    manifest, clip_base = load_clip_manifest(clips)
    if library is None:
        from stylize.database import DEFAULT_NAME, default_database

        library, library_name = default_database().takes, library_name or DEFAULT_NAME
    lib = style_features(library)
    by_id = {c.clip_id: c for c in stim.clips}
    takes: dict[str, Take] = {}
    for c in manifest.clips:
        if c.clip_id not in by_id:
            raise ToonfaceError(f"clip {c.clip_id!r} is not in the stimulus manifest", path=stimuli)
        takes[c.clip_id] = read_take(resolve(stim_base, by_id[c.clip_id].take))
    mocap_of = {(c.emotion, c.example): takes[c.clip_id] for c in manifest.clips if c.condition == "mocap"}
    out = []
    for c in manifest.clips:
        take = takes[c.clip_id]
        sty, _ = split_channels(take, stylized, from_mocap, unlisted)
        example = c.example
        source = take.meta.get("refined_from")
        if isinstance(source, str) and source.rsplit("-", 1)[-1].isdigit():
            example = int(source.rsplit("-", 1)[-1])
        mocap = None if c.condition == "artist" else mocap_of.get((c.emotion, example))
        try:
            props = measure_clip(take, sty, lib, mocap, clip_seconds(c.frames, c.fps))
        except ToonfaceError as exc:
            raise ToonfaceError(f"clip {c.clip_id!r}: {exc}", path=stimuli) from None
        if frames:
            props["motion_energy"] = motion_energy(Path(resolve(clip_base, c.path)))
        out.append(
            ClipProperties(
                clip_id=c.clip_id, condition=c.condition, emotion=c.emotion, example=c.example,
                sha256=c.sha256, properties=props,
            )
        )  # fmt: skip
    return PropertiesFile(library=library_name, clips=out)


def build_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="toonface study properties", description="measure what a model observer sees of each clip"
    )
    p.add_argument("--stimuli", required=True, type=Path, help="the stimulus manifest (takes of the clips)")
    p.add_argument("--clips", required=True, type=Path, help="the clip manifest (clips/manifest.json)")
    p.add_argument("--protocol", type=Path, help="protocol TOML: its [channels] say which are stylized")
    p.add_argument("--out", type=Path, help="default: properties.json beside --clips")
    p.add_argument("--no-frames", action="store_true", help="leave out motion_energy (no decoding)")
    return p


def main(argv: list[str] | None = None) -> int:
    """``toonface study properties``: write the clips' properties file."""
    args = build_parser().parse_args(argv)
    from protocol.config import load_config

    config, _, _ = load_config(args.protocol)
    ch = config.channels
    props = measure_clips(
        args.stimuli, args.clips, ch.stylized, ch.from_mocap, ch.unlisted, frames=not args.no_frames
    )
    out = args.out or args.clips.parent / "properties.json"
    with atomic_write(out) as fh:
        fh.write(props.to_json())
    print(f"{len(props.clips)} clips measured: {out}")
    return 0
