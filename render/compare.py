"""Side-by-side MP4 of several conditions of one sentence (parent side).

Each input clip is scaled to the same height, labelled at the top, and the
clips are stacked left to right; the audio of the first clip with sound is
kept.  The result has as many frames as the longest input (shorter inputs
hold their last frame).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from common.atomic import atomic_path
from common.errors import ToonfaceError
from render.encode import _tool, probe, readable


def _escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace(":", "\\:").replace("'", "\\'").replace("%", "\\%")


def compare_videos(videos: list[str | Path], out: str | Path, labels: list[str] | None = None,
                   height: int = 360) -> Path:  # fmt: skip
    """Stack ``videos`` side by side with ``labels`` into ``out`` (H.264 yuv420p; AAC if one has sound)."""
    if len(videos) < 2:
        raise ToonfaceError("compare needs at least two clips")
    labels = list(labels or [Path(v).stem for v in videos])
    if len(labels) != len(videos):
        raise ToonfaceError(f"compare: {len(labels)} labels for {len(videos)} clips")
    audio_from = None
    fps = None
    for i, v in enumerate(videos):
        if not Path(v).is_file():
            raise ToonfaceError("clip does not exist", path=v)
        info = probe(v)
        for s in info["streams"]:
            if s["codec_type"] == "audio" and audio_from is None:
                audio_from = i
            if s["codec_type"] == "video" and fps is None:
                fps = s.get("avg_frame_rate") or s.get("r_frame_rate")
    import matplotlib

    font = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
    h = int(height) // 2 * 2
    chains = []
    for i, lab in enumerate(labels):
        chains.append(
            f"[{i}:v]fps={fps},scale=-2:{h},drawtext=fontfile='{font}':text='{_escape(lab)}':"
            f"x=(w-text_w)/2:y=8:fontsize={max(12, h // 18)}:fontcolor=black:box=1:boxcolor=white@0.7[v{i}]"
        )
    stack = "".join(f"[v{i}]" for i in range(len(videos)))
    graph = ";".join(chains) + f";{stack}hstack=inputs={len(videos)}[out]"
    cmd = [_tool("ffmpeg"), "-nostdin", "-y", "-v", "error"]
    for v in videos:
        cmd += ["-i", str(v)]
    cmd += ["-filter_complex", graph, "-map", "[out]"]
    if audio_from is not None:
        cmd += ["-map", f"{audio_from}:a:0", "-c:a", "aac"]
    out = Path(out)
    with atomic_path(out) as tmp:
        cmd += ["-c:v", "libx264", "-preset", "veryfast", "-pix_fmt", "yuv420p", "-f", "mp4", str(tmp)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            msg = (proc.stderr.strip().splitlines() or ["unknown error"])[-1]
            raise ToonfaceError(f"ffmpeg could not stack the clips: {msg}", path=out)
    readable(out)
    return out


def compare_takes(
    takes: list[str | Path],
    out: str | Path,
    labels: list[str] | None = None,
    rig: str = "toonface-head",
    width: int = 320,
    height: int = 240,
    audio: str | Path | None = None,
    jobs: int = 2,
    progress: bool = False,
) -> Path:
    """Render ``takes`` on one rig (same camera, light, size) and stack them side by side.

    For checking stimuli before the clips of a study exist; ``audio`` (a WAV)
    goes with the first take.
    """
    import json
    import tempfile

    from render.clips import render_clips

    labels = list(labels or [Path(t).stem for t in takes])
    with tempfile.TemporaryDirectory(prefix="toonface-compare-") as tmp:
        clips = []
        for i, t in enumerate(takes):
            clips.append({"clip_id": f"c{i}", "take": str(Path(t).resolve()), "condition": labels[i],
                          "emotion": "compare", "example": 1, "rig": rig,
                          "audio": str(Path(audio).resolve()) if (audio and i == 0) else None})  # fmt: skip
        manifest = {
            "schema": "toonface.stimuli/1",
            "render": {"width": width, "height": height},
            "clips": clips,
        }
        stim = Path(tmp) / "stimuli.json"
        stim.write_text(json.dumps(manifest), encoding="utf-8")
        summary = render_clips(stim, Path(tmp) / "clips", jobs=jobs, progress=progress)
        if summary.failed:
            raise ToonfaceError(f"compare: {summary.failed[0].error}")
        videos = [Path(tmp) / "clips" / f"c{i}.mp4" for i in range(len(takes))]
        return compare_videos(videos, out, labels, height)
