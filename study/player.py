"""Clip playback that is proven to reach the screen: preloaded frames as ImageStim textures.

PsychoPy's MovieStim lost frames to black in 2025.2-2026.1 (psychopy issue
7567) and its docs warn about audio sync with ffpyplayer.  This player
decodes the clip with ffmpeg before the trial (so decoding never competes
with the flips), shows frame ``i`` at ``t0 + i / fps`` on the screen refresh
it falls on, plays the audio through ``psychopy.sound`` from a WAV extracted
once per clip, logs the flip time of every shown frame and counts the
frames that missed their refresh (a clip frame whose refresh was skipped
because the previous flip came late).

Simulated sessions (``realtime=False``) flip every ``frame_step``-th frame
once, as fast as the GPU allows, without vsync: the same drawing code, no
waiting; the frames skipped by design are not counted as dropped.

Only :mod:`study.experiment` imports this module (it imports psychopy).
"""

from __future__ import annotations

import collections
import hashlib
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from psychopy import core, visual

from data_schema.clips import ClipEntry
from stylize.errors import ToonfaceError

DECODE_CACHE_BYTES = 512 * 2**20


@dataclass
class PlaybackLog:
    """What one playback put on the screen."""

    flips: list[tuple[int, float, int]] = field(
        default_factory=list
    )  # (clip frame, flip time, dropped before it)
    dropped: int = 0
    aborted: bool = False  # escape pressed during the clip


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


def to_texture(frame: np.ndarray) -> np.ndarray:
    """uint8 RGB image (row 0 at the top) to an ImageStim array: float -1..1, row 0 at the bottom.

    PsychoPy draws numpy textures with row 0 at the bottom of the screen (checked
    against an X screen grab in tests), so the rows are flipped here.
    """
    return np.flipud(frame).astype(np.float32) * np.float32(2.0 / 255.0) - np.float32(1.0)


class FramePlayer:
    """Plays clips in one window; one instance per session.

    Parameters
    ----------
    win
        The session's window (units "height").
    clip_height
        Clip height as a fraction of the window height.
    realtime
        True for participants (vsync, frame timing, audio); False for
        simulated sessions (no waits, every ``frame_step``-th frame).
    frame_step
        Show every n-th frame when not real time.
    volume
        Audio volume.
    """

    def __init__(
        self,
        win: visual.Window,
        clip_height: float = 0.7,
        realtime: bool = True,
        frame_step: int = 1,
        volume: float = 1.0,
    ) -> None:
        self.win = win
        self.clip_height = clip_height
        self.realtime = realtime
        self.frame_step = 1 if realtime else frame_step
        self.volume = volume
        self._cache: collections.OrderedDict[Path, np.ndarray] = collections.OrderedDict()
        self._tmp = tempfile.TemporaryDirectory(prefix="toonface-audio-")
        self._sounds: dict[Path, object] = {}
        self.audio_available: bool | None = None
        self.stim = visual.ImageStim(
            win, image=np.zeros((2, 2, 3), np.float32), units="height", interpolate=True
        )

    def frames(self, path: Path, clip: ClipEntry) -> np.ndarray:
        """Decoded frames of a clip (kept in a bounded cache: clips repeat within a block)."""
        if path in self._cache:
            self._cache.move_to_end(path)
            return self._cache[path]
        data = decode_frames(path, clip.width, clip.height, self.frame_step)
        self._cache[path] = data
        while sum(a.nbytes for a in self._cache.values()) > DECODE_CACHE_BYTES and len(self._cache) > 1:
            self._cache.popitem(last=False)
        return data

    def sound(self, path: Path) -> object | None:
        """A psychopy Sound of the clip's audio, or None (no track, or no audio device)."""
        if path in self._sounds:
            return self._sounds[path]
        snd = None
        wav = extract_wav(path, Path(self._tmp.name))
        if wav is not None and self.audio_available is not False:
            try:
                from psychopy import sound

                snd = sound.Sound(str(wav), volume=self.volume)
                self.audio_available = True
            except Exception:
                self.audio_available = False
                snd = None
        self._sounds[path] = snd
        return snd

    def prepare(self, path: Path, clip: ClipEntry, audio: bool) -> None:
        """Decode (and load the audio of) a clip before its trial starts."""
        self.frames(path, clip)
        if audio:
            self.sound(path)

    def _size(self, clip: ClipEntry) -> tuple[float, float]:
        return (self.clip_height * clip.width / clip.height, self.clip_height)

    def play(self, path: Path, clip: ClipEntry, audio: bool, check_escape=None, on_flip=None) -> PlaybackLog:
        """Show the clip; return its flip log and dropped-frame count.

        ``check_escape()`` is polled every refresh (True stops the clip);
        ``on_flip(clip_frame)`` is called right after each flip (tests grab the screen there).
        """
        data = self.frames(path, clip)
        self.stim.size = self._size(clip)
        snd = self.sound(path) if audio and self.realtime else None
        log = PlaybackLog()
        if not self.realtime:
            for k in range(len(data)):
                self.stim.image = to_texture(data[k])
                self.stim.draw()
                self.win.flip()
                log.flips.append((k * self.frame_step, core.getTime(), 0))
                if on_flip is not None:
                    on_flip(k * self.frame_step)
                if check_escape is not None and check_escape():
                    log.aborted = True
                    break
            return log
        period = self.win.monitorFramePeriod or 1 / 60
        fps, n = clip.fps, len(data)
        shown, t0 = -1, None
        if snd is not None:
            snd.play()
        while True:
            if t0 is None:
                due = 0
            else:
                # the frame that should be on screen at the coming refresh
                due = int((core.getTime() + period - t0) * fps + 1e-6)
            if due >= n:
                break
            if due != shown:
                if due > shown + 1:
                    log.dropped += due - shown - 1
                self.stim.image = to_texture(data[due])
                missed = due - shown - 1 if shown >= 0 else 0
                shown = due
            else:
                missed = -1
            self.stim.draw()
            self.win.flip()
            now = core.getTime()
            if t0 is None:
                t0 = now
            if missed >= 0:
                log.flips.append((shown, now, missed))
                if on_flip is not None:
                    on_flip(shown)
            if check_escape is not None and check_escape():
                log.aborted = True
                break
        if snd is not None:
            snd.stop()
        return log

    def close(self) -> None:
        for snd in self._sounds.values():
            if snd is not None:
                try:
                    snd.stop()
                except Exception:
                    pass
        self._tmp.cleanup()
