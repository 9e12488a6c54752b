"""Side-by-side MP4 of several conditions of one sentence (parent side).

Each input clip is scaled to the same height, labelled at the top, and the
clips are stacked left to right; the audio of the first clip with sound is
kept.  The result has as many frames as the longest input (shorter inputs
hold their last frame).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from render.encode import _tool, probe, readable
from stylize.atomic import atomic_path
from stylize.errors import ToonfaceError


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
