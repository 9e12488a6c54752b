"""Decode clips with ffmpeg: video frames to RGB arrays, the audio track to WAV (no psychopy)."""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

import numpy as np

from common.errors import ToonfaceError


def decode_frames(path: Path, width: int, height: int, frame_step: int = 1) -> np.ndarray:
    """Decode a clip to (n, height, width, 3) uint8 RGB with ffmpeg, keeping every ``frame_step``-th frame."""
    vf = f"scale={width}:{height}:flags=neighbor"
    if frame_step > 1:
        vf = f"select=not(mod(n\\,{frame_step})),{vf}"
    cmd = ["ffmpeg", "-v", "error", "-nostdin", "-i", str(path), "-map", "0:v:0", "-vf", vf]
    cmd += ["-fps_mode", "passthrough", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"]
    proc = subprocess.run(cmd, capture_output=True)
    if proc.returncode != 0:
        msg = proc.stderr.decode(errors="replace").strip().splitlines()
        raise ToonfaceError(f"cannot decode clip ({msg[-1] if msg else 'ffmpeg failed'})", path=path)
    frame_bytes = width * height * 3
    n = len(proc.stdout) // frame_bytes
    if n == 0:
        raise ToonfaceError("clip has no video frames", path=path)
    return np.frombuffer(proc.stdout[: n * frame_bytes], np.uint8).reshape(n, height, width, 3)


def extract_wav(path: Path, folder: Path) -> Path | None:
    """The clip's audio track as a 16-bit WAV in ``folder`` (None if the clip has no audio)."""
    out = folder / (hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:16] + ".wav")
    if out.exists():
        return out
    cmd = ["ffmpeg", "-v", "error", "-nostdin", "-y", "-i", str(path), "-map", "0:a:0?", "-vn"]
    cmd += ["-acodec", "pcm_s16le", "-ar", "44100", str(out)]
    proc = subprocess.run(cmd, capture_output=True)
    if proc.returncode != 0 or not out.exists() or out.stat().st_size <= 44:
        out.unlink(missing_ok=True)
        return None
    return out
