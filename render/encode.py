"""PNG frames (+ WAV) -> MP4 with ffmpeg, and ffprobe for checking clips (no bpy).

Video is H.264 in yuv420p at exactly the clip's frame count and rate
(the folder holds exactly that many frames); audio, when given, is AAC padded with silence or cut to the
video's duration so both streams end together.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from fractions import Fraction
from pathlib import Path
from typing import Any

from common.errors import ToonfaceError


def _tool(name: str) -> str:
    exe = shutil.which(name)
    if exe is None:
        raise ToonfaceError(f"{name} is not installed (apt-get install ffmpeg)")
    return exe


def readable(path: str | Path) -> None:
    """Give a finished output the usual permissions (temporary files are created 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def rate(fps: float) -> str:
    """ffmpeg's rational spelling of a frame rate (29.97 -> 30000/1001)."""
    f = Fraction(fps).limit_denominator(1001)
    return f"{f.numerator}/{f.denominator}"


def encode_mp4(pattern: str | Path, frames: int, fps: float, out: str | Path,
               audio: str | Path | None = None, crf: int = 18) -> None:  # fmt: skip
    """Encode ``pattern`` (e.g. ``dir/f_%05d.png``, numbered from 0) into ``out``.

    Raises :class:`ToonfaceError` with ffmpeg's last message on failure.
    """
    cmd = [_tool("ffmpeg"), "-nostdin", "-y", "-v", "error", "-framerate", rate(fps), "-start_number", "0",
           "-i", str(pattern)]  # fmt: skip
    if audio is not None:
        cmd += ["-i", str(audio)]
    # No -frames:v: it ends the mux at the last video packet and cuts the audio
    # short; the folder holds exactly ``frames`` images, so the count is exact.
    cmd += ["-map", "0:v:0", "-c:v", "libx264", "-preset", "veryfast",
            "-crf", str(crf), "-pix_fmt", "yuv420p", "-r", rate(fps)]  # fmt: skip
    if audio is not None:
        duration = frames / fps
        cmd += ["-map", "1:a:0", "-c:a", "aac", "-b:a", "128k", "-af", f"apad,atrim=end={duration:.6f}"]
    cmd += ["-movflags", "+faststart", "-f", "mp4", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        msg = (proc.stderr.strip().splitlines() or ["unknown error"])[-1]
        raise ToonfaceError(f"ffmpeg could not encode the clip: {msg}")


def probe(path: str | Path) -> dict[str, Any]:
    """ffprobe's view of a clip: streams with codec, size, pix_fmt, rate and counted frames."""
    cmd = [_tool("ffprobe"), "-v", "error", "-count_frames", "-show_streams", "-show_format",
           "-of", "json", str(path)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        msg = (proc.stderr.strip().splitlines() or ["unknown error"])[-1]
        raise ToonfaceError(f"ffprobe cannot read the clip: {msg}", path=path)
    return json.loads(proc.stdout)


def check_wav(path: str | Path) -> None:
    """Raise :class:`ToonfaceError` unless ``path`` is an audio file ffprobe can read."""
    p = Path(path)
    if not p.is_file():
        raise ToonfaceError("audio file does not exist", path=p)
    info = probe(p)
    if not any(s.get("codec_type") == "audio" for s in info.get("streams", [])):
        raise ToonfaceError("audio file has no audio stream", path=p)
