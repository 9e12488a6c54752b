"""Tiny synthetic clips and manifests for tests and demos (no renderer needed).

Each frame is split into a top and a bottom half of two solid colours, so a
test can tell which frame is on the screen and that it is not upside down.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pytest

from common.errors import ToonfaceError
from data_schema.clips import ClipEntry, ClipManifest

Colour = tuple[int, int, int]


def frame_colours(index: int, n: int) -> tuple[Colour, Colour]:
    """Distinct (top, bottom) colours of frame ``index`` of ``n``: a hue walk, bottom its complement."""
    import colorsys

    h = (index / max(n, 1)) % 1.0
    top = tuple(round(255 * c) for c in colorsys.hsv_to_rgb(h, 0.9, 0.9))
    bottom = tuple(round(255 * c) for c in colorsys.hsv_to_rgb((h + 0.5) % 1.0, 0.7, 0.5))
    return top, bottom  # type: ignore[return-value]


def make_frames(n: int, width: int, height: int) -> np.ndarray:
    """(n, height, width, 3) uint8 frames, top/bottom halves in :func:`frame_colours`."""
    frames = np.empty((n, height, width, 3), np.uint8)
    for i in range(n):
        top, bottom = frame_colours(i, n)
        frames[i, : height // 2] = top
        frames[i, height // 2 :] = bottom
    return frames


def make_clip(
    path: str | Path,
    frames: int = 8,
    fps: float = 24.0,
    width: int = 64,
    height: int = 48,
    audio: bool = True,
) -> Path:
    """Encode a clip with ffmpeg (H.264, lossless-ish, optional 440 Hz AAC track)."""
    path = Path(path)
    data = make_frames(frames, width, height)
    cmd = ["ffmpeg", "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}"]
    cmd += ["-r", str(fps), "-i", "-"]
    if audio:
        cmd += ["-f", "lavfi", "-i", f"sine=frequency=440:sample_rate=44100:duration={frames / fps:.3f}"]
    cmd += ["-c:v", "libx264", "-qp", "0", "-pix_fmt", "yuv444p", "-g", "1"]
    if audio:
        cmd += ["-c:a", "aac", "-shortest"]
    cmd += [str(path)]
    proc = subprocess.run(cmd, input=data.tobytes(), capture_output=True)
    if proc.returncode != 0:
        raise ToonfaceError(f"ffmpeg failed: {proc.stderr.decode(errors='replace').strip()}", path=path)
    return path


def make_clip_set(
    folder: str | Path,
    conditions: Sequence[str],
    emotions: Iterable[str] = ("anger", "happiness"),
    examples: int = 1,
    frames: int = 8,
    fps: float = 24.0,
    width: int = 64,
    height: int = 48,
    audio: bool = True,
) -> Path:
    """Make one clip per (condition, emotion, example) and a manifest.json; return the manifest path.

    Identical clips are encoded once and copied (hard-linked) to keep tests fast.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    master = make_clip(folder / "_master.mp4", frames, fps, width, height, audio)
    digest = hashlib.sha256(master.read_bytes()).hexdigest()
    entries = []
    for emotion in emotions:
        for condition in conditions:
            for example in range(1, examples + 1):
                clip_id = f"{emotion}-{condition}-{example}"
                target = folder / f"{clip_id}.mp4"
                if not target.exists():
                    target.hardlink_to(master)
                entries.append(
                    ClipEntry(
                        clip_id=clip_id,
                        condition=condition,
                        emotion=emotion,
                        example=example,
                        path=target.name,
                        frames=frames,
                        fps=fps,
                        duration=frames / fps,
                        sha256=digest,
                        width=width,
                        height=height,
                        audio=audio,
                    )
                )
    manifest = ClipManifest(clips=entries)
    out = folder / "manifest.json"
    out.write_text(manifest.model_dump_json(by_alias=True, indent=2), encoding="utf-8")
    write_fixture_properties(manifest, folder / "properties.json")
    return out


def write_fixture_properties(manifest: ClipManifest, path: Path) -> Path:
    """A properties file for the model observer beside a fixture clip set (made-up values, not measured).

    The values step with the clip's place in the manifest, so the simulated
    ratings differ from clip to clip; a test of what the properties of real
    clips do measures them (``protocol.clip_properties``).
    """
    from data_schema.clip_properties import ClipProperties, PropertiesFile

    clips = []
    for i, c in enumerate(manifest.clips):
        props = {"style_distance": 0.3 + 0.05 * (i % 5), "rms_to_mocap": 0.01 * (1 + i % 3),
                 "log_jitter": -3.0 + 0.2 * (i % 4), "range": 0.2 + 0.03 * (i % 3),
                 "lr_asymmetry": 0.05, "holds": 0.1 * (i % 2), "motion_energy": 0.01}  # fmt: skip
        clips.append(ClipProperties(clip_id=c.clip_id, condition=c.condition, emotion=c.emotion,
                                    example=c.example, sha256=c.sha256, properties=props))  # fmt: skip
    path.write_text(PropertiesFile(clips=clips).to_json(), encoding="utf-8")
    return path


SHORT_PROTOCOL = """\
seed = {seed}

[study]
conditions = ["artist", "hmm"]
examples = 1
repetitions = {repetitions}
practice_trial = {practice}
fullscreen = false
fixation_duration = {fixation}
audio_blocks = {audio_blocks}

[[study.refined_clips]]
condition = "hmm-refined"
emotion = "anger"
example = 1

[[study.refined_clips]]
condition = "hmm-refined"
emotion = "happiness"
example = 1

[study.player]
window_size = [160, 120]

[simulation]
participants = 2
female = 1
refined_participants = 1
refined_female = 0

[simulation.model]
frame_step = 2
"""


def write_short_protocol(
    path: str | Path,
    seed: int = 7,
    repetitions: int = 1,
    practice: bool = True,
    fixation: float = 0.0,
    audio_blocks: Sequence[int] = (3,),
) -> Path:
    """A shortened protocol for tests: 2 conditions x 2 emotions x 1 example, tiny window."""
    path = Path(path)
    text = SHORT_PROTOCOL.format(
        seed=seed,
        repetitions=repetitions,
        practice=str(practice).lower(),
        fixation=fixation,
        audio_blocks=list(audio_blocks),
    )
    path.write_text(text, encoding="utf-8")
    return path


def display_kit(
    factory, name: str, conditions: Sequence[str] = ("artist", "hmm"), practice: bool = False
) -> tuple[Path, Path, Path]:
    """(folder, protocol, clip manifest) of a display test module: 8-frame clips of ``conditions`` and
    the short protocol; skips the module when there is no display (run under xvfb-run)."""
    if not os.environ.get("DISPLAY"):
        pytest.skip("no display (run under xvfb-run)")
    root = factory.mktemp(name)
    manifest = make_clip_set(root / "clips", list(conditions), frames=8, fps=24.0)
    protocol = write_short_protocol(root / "protocol.toml", practice=practice)
    return root, protocol, manifest


# ALSA configurations for tests (ALSA_CONFIG_PATH replaces the system's): a null output device
# found by name, as on a lab machine without a sound card set up for testing; and no device at all
ALSA_NULL = """\
pcm.!default { type null }
pcm.toonface_null { type null hint { show on description "toonface test output (null)" } }
ctl.!default { type hw card 0 }
"""
ALSA_NONE = """\
pcm.!default { type hw card 99 }
ctl.!default { type hw card 99 }
"""


def alsa_env(folder: str | Path, devices: bool, base: dict | None = None) -> dict[str, str]:
    """An environment whose ALSA sees only ``toonface_null`` (``devices``) or no output device."""
    import os

    path = Path(folder) / ("asound-null.conf" if devices else "asound-none.conf")
    path.write_text(ALSA_NULL if devices else ALSA_NONE, encoding="utf-8")
    env = dict(os.environ if base is None else base)
    env["ALSA_CONFIG_PATH"] = str(path)
    return env


def unprivileged(cmd: list[str]) -> list[str]:
    """``cmd`` without root's power to write anywhere (the tests run as root here, a lab user is not).

    ``setpriv`` drops CAP_DAC_OVERRIDE from the bounding set, so a 0555 folder
    refuses writes with EACCES as it does for any other user.
    """
    import os
    import shutil

    if os.geteuid() != 0:
        return cmd
    if shutil.which("setpriv") is None:
        raise RuntimeError("setpriv (util-linux) is needed to test unwritable folders as root")
    return ["setpriv", "--bounding-set", "-dac_override,-dac_read_search", "--", *cmd]
