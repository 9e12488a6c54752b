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
import tempfile
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
from psychopy import core, visual

from common.errors import ToonfaceError
from data_schema.clips import ClipEntry
from study.clipdecode import decode_frames, extract_wav
from study.trialloop import PlaybackLog

DECODE_CACHE_BYTES = 512 * 2**20

__all__ = ["FramePlayer", "PlaybackLog", "texture_range_is_signed", "to_texture"]


def to_texture(frame: np.ndarray, signed: bool) -> np.ndarray:
    """uint8 RGB image (row 0 at the top) to an ImageStim array, row 0 at the bottom.

    PsychoPy draws numpy textures with row 0 at the bottom of the screen
    (checked against an X screen grab in tests), so rows are flipped.  Its
    docs say float textures span -1 (black) .. 1 (white) (``signed``); with
    psychopy 2026.2 on Mesa they are drawn as 0 .. 1 instead, so the range
    is measured on the session's window (:func:`texture_range_is_signed`).
    """
    out = np.flipud(frame).astype(np.float32)
    if signed:
        return out * np.float32(2.0 / 255.0) - np.float32(1.0)
    return out * np.float32(1.0 / 255.0)


def texture_range_is_signed(win: visual.Window) -> bool:
    """Draw a 0.5-grey float texture into the back buffer and read it back: -1..1 or 0..1?

    Raises ToonfaceError if neither (clip frames would not reach the screen as decoded).
    """
    probe = visual.ImageStim(win, image=np.full((4, 4, 3), 0.5, np.float32), size=(2, 2), units="norm")
    probe.draw()
    shot = np.asarray(win._getFrame(buffer="back"), dtype=float)
    win.clearBuffer()
    h, w = shot.shape[:2]
    value = shot[h // 2, w // 2].mean()
    if abs(value - 191.25) < 12:
        return True
    if abs(value - 127.5) < 12:
        return False
    raise ToonfaceError(
        f"a 0.5-grey texture drew as {value:.0f}/255: clip frames would not reach the screen as decoded "
        "(check the OpenGL driver or use another psychopy version)"
    )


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
    require_audio
        A clip whose sound cannot be loaded is an error (a real participant's
        session stops, every answer so far is saved) instead of playing muted.
    """

    def __init__(
        self,
        win: visual.Window,
        clip_height: float = 0.7,
        realtime: bool = True,
        frame_step: int = 1,
        volume: float = 1.0,
        require_audio: bool = False,
    ) -> None:
        self.win = win
        self.clip_height = clip_height
        self.realtime = realtime
        self.frame_step = 1 if realtime else frame_step
        self.volume = volume
        self.require_audio = require_audio
        self._cache: collections.OrderedDict[Path, np.ndarray] = collections.OrderedDict()
        self._pending: dict[Path, Future] = {}
        self._decoder = ThreadPoolExecutor(max_workers=1, thread_name_prefix="toonface-decode")
        self._tmp = tempfile.TemporaryDirectory(prefix="toonface-audio-")
        self._sounds: dict[Path, object] = {}
        self.audio_available: bool | None = None
        self.signed = texture_range_is_signed(win)
        self.stim = visual.ImageStim(
            win, image=np.zeros((2, 2, 3), np.float32), units="height", interpolate=True
        )

    def decode_size(self, clip: ClipEntry) -> tuple[int, int]:
        """Pixel size to decode at: the clip's own, or the size it has on screen if that is smaller.

        The screen cannot show more pixels than it has, and a smaller texture
        uploads faster (what keeps 640x480 clips fluid on software OpenGL).
        """
        on_screen = int(self.win.size[1] * self.clip_height)
        if on_screen >= clip.height:
            return clip.width, clip.height
        height = max(2, on_screen // 2 * 2)
        width = max(2, round(clip.width * height / clip.height / 2) * 2)
        return width, height

    def frames(self, path: Path, clip: ClipEntry) -> np.ndarray:
        """Decoded frames of a clip (kept in a bounded cache: clips repeat within a block)."""
        if path in self._cache:
            self._cache.move_to_end(path)
            return self._cache[path]
        pending = self._pending.pop(path, None)
        data = (
            pending.result()
            if pending is not None
            else decode_frames(path, *self.decode_size(clip), self.frame_step)
        )
        self._cache[path] = data
        while sum(a.nbytes for a in self._cache.values()) > DECODE_CACHE_BYTES and len(self._cache) > 1:
            self._cache.popitem(last=False)
        return data

    def prefetch(self, path: Path, clip: ClipEntry) -> None:
        """Decode the next trial's clip in the background (ffmpeg runs while questions are answered)."""
        if path in self._cache or path in self._pending:
            return
        self._pending[path] = self._decoder.submit(
            decode_frames, path, *self.decode_size(clip), self.frame_step
        )

    def sound(self, path: Path) -> object | None:
        """A psychopy Sound of the clip's audio, or None (no track, or no audio device)."""
        if path in self._sounds:
            return self._sounds[path]
        snd = None
        wav = extract_wav(path, Path(self._tmp.name))
        if wav is None and self.require_audio:
            raise ToonfaceError("clip has no audio track, but its block is played with sound", path=path)
        if wav is not None and self.audio_available is not False:
            try:
                from psychopy import sound

                snd = sound.Sound(str(wav), volume=self.volume)
                self.audio_available = True
            except Exception as exc:
                if self.require_audio:
                    raise ToonfaceError(f"cannot play the clip's sound ({exc})", path=path) from None
                self.audio_available = False
                snd = None
        self._sounds[path] = snd
        return snd

    def prepare(self, path: Path, clip: ClipEntry, audio: bool) -> None:
        """Decode (and load the audio of) a clip before its trial starts.

        Simulated sessions (not real time) do not load or play audio: a clip
        shown at n-times speed has no meaningful sound, and Xvfb has no device.
        """
        self.frames(path, clip)
        if audio and self.realtime:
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
                self.stim.image = to_texture(data[k], self.signed)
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
                self.stim.image = to_texture(data[due], self.signed)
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
        self._decoder.shutdown(wait=True, cancel_futures=True)
        for snd in self._sounds.values():
            if snd is not None:
                try:
                    snd.stop()
                except Exception:
                    pass
        self._tmp.cleanup()
