"""Checks of the machine and the clips before a session writes or shows anything (no psychopy).

- :func:`check_display`: ``DISPLAY`` is set, the X server accepts a
  connection, it has the configured screen and OpenGL (GLX) -- what
  PsychoPy's pyglet window needs; checked through libX11 with ctypes, in
  milliseconds, without importing pyglet.
- :func:`verify_clips`: every clip the experiment shows is a non-empty file
  whose sha256 is the one in the clip manifest (a truncated or changed clip
  is caught here, not after 24 answers), and ffmpeg decodes all of its
  frames at the manifest's size, with an audio track where the session
  plays sound.

Each raises :class:`~common.errors.ToonfaceError` with one line naming the
file and what is wrong; ``tests/test_study_preflight.py`` has a test per check.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import hashlib
import json
import os
import subprocess
import time
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from common.errors import ToonfaceError
from data_schema.clips import ClipEntry

ClipSet = dict[tuple[str, str, int], tuple[ClipEntry, Path]]
XVFB_HINT = "for a test: xvfb-run -a -s '-screen 0 1024x768x24' toonface study run ..."


def check_display(screen: int = 0) -> tuple[int, int]:
    """Check the X display PsychoPy will open its window on; return the screen's (width, height) in pixels."""
    name = os.environ.get("DISPLAY", "")
    if not name:
        raise ToonfaceError(
            "no display: DISPLAY is not set (run the session on the lab machine's desktop; " + XVFB_HINT + ")"
        )
    lib = ctypes.util.find_library("X11")
    if lib is None:
        raise ToonfaceError("no display: libX11 is not installed (apt-get install libx11-6)")
    x11 = ctypes.CDLL(lib)
    x11.XOpenDisplay.restype = ctypes.c_void_p
    x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
    for f in ("XScreenCount", "XDisplayWidth", "XDisplayHeight"):
        getattr(x11, f).restype = ctypes.c_int
    x11.XScreenCount.argtypes = [ctypes.c_void_p]
    x11.XDisplayWidth.argtypes = x11.XDisplayHeight.argtypes = [ctypes.c_void_p, ctypes.c_int]
    x11.XQueryExtension.argtypes = [ctypes.c_void_p, ctypes.c_char_p] + [ctypes.POINTER(ctypes.c_int)] * 3
    dpy = x11.XOpenDisplay(None)
    for pause in (0.25, 0.5, 1.0):  # a busy X server may refuse a connection for a moment
        if dpy:
            break
        time.sleep(pause)
        dpy = x11.XOpenDisplay(None)
    if not dpy:
        raise ToonfaceError(
            f"cannot open display {name!r}: no X server there, or this user may not use it "
            "(check DISPLAY, XAUTHORITY, xhost)"
        )
    try:
        screens = _xinerama_heads(dpy) or x11.XScreenCount(dpy)
        if screen >= screens:
            raise ToonfaceError(
                f"[study.player] screen = {screen}, but display {name!r} has {screens} screen(s) "
                f"(0..{screens - 1})"
            )
        a, b, c = ctypes.c_int(), ctypes.c_int(), ctypes.c_int()
        if not x11.XQueryExtension(dpy, b"GLX", ctypes.byref(a), ctypes.byref(b), ctypes.byref(c)):
            raise ToonfaceError(
                f"display {name!r} has no OpenGL (GLX extension): PsychoPy cannot open its window there"
            )
        x_screen = 0 if screens > x11.XScreenCount(dpy) else screen
        return x11.XDisplayWidth(dpy, x_screen), x11.XDisplayHeight(dpy, x_screen)
    finally:
        x11.XCloseDisplay(dpy)


def _xinerama_heads(dpy: int) -> int:
    """Monitors of one X screen (Xinerama, what pyglet calls screens); 0 if Xinerama is absent or off."""
    lib = ctypes.util.find_library("Xinerama")
    if lib is None:
        return 0
    xin = ctypes.CDLL(lib)
    xin.XineramaIsActive.argtypes = [ctypes.c_void_p]
    xin.XineramaQueryScreens.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int)]
    xin.XineramaQueryScreens.restype = ctypes.c_void_p
    if not xin.XineramaIsActive(ctypes.c_void_p(dpy)):
        return 0
    n = ctypes.c_int()
    info = xin.XineramaQueryScreens(ctypes.c_void_p(dpy), ctypes.byref(n))
    if info:
        ctypes.CDLL(ctypes.util.find_library("X11")).XFree(ctypes.c_void_p(info))
    return n.value


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _probe(path: Path, clip_id: str) -> dict:
    """ffprobe with every frame decoded: the streams, the decoded frame count, the decoder's errors."""
    cmd = ["ffprobe", "-v", "error", "-count_frames", "-show_entries"]
    cmd += ["stream=codec_type,width,height,nb_read_frames", "-of", "json", str(path)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except FileNotFoundError:
        raise ToonfaceError("ffprobe is not installed (apt-get install ffmpeg)") from None
    errors = [ln.removeprefix(f"{path}: ") for ln in proc.stderr.splitlines() if ln.strip()]
    if proc.returncode != 0 or errors:
        why = errors[-1] if errors else f"ffprobe exit {proc.returncode}"
        raise ToonfaceError(f"clip {clip_id!r} does not decode ({why})", path=path)
    return json.loads(proc.stdout or "{}")


def _check_decodes(clip: ClipEntry, path: Path, need_audio: bool) -> None:
    streams = _probe(path, clip.clip_id).get("streams", [])
    video = [s for s in streams if s.get("codec_type") == "video"]
    if not video:
        raise ToonfaceError(f"clip {clip.clip_id!r} has no video stream", path=path)
    v = video[0]
    frames = int(v.get("nb_read_frames") or 0)
    if frames != clip.frames:
        raise ToonfaceError(
            f"clip {clip.clip_id!r}: {frames} frames decode, the manifest says {clip.frames}", path=path
        )
    if (v.get("width"), v.get("height")) != (clip.width, clip.height):
        raise ToonfaceError(
            f"clip {clip.clip_id!r} is {v.get('width')}x{v.get('height')}, the manifest says "
            f"{clip.width}x{clip.height}",
            path=path,
        )
    if need_audio and not any(s.get("codec_type") == "audio" for s in streams):
        raise ToonfaceError(
            f"clip {clip.clip_id!r} has no audio track, but it is shown in a block with sound", path=path
        )


def verify_clips(
    clips: ClipSet,
    manifest_path: str | Path,
    *,
    decode: bool = True,
    audio_keys: Iterable[tuple[str, str, int]] = (),
    jobs: int = 2,
) -> None:
    """Check every clip's file: it exists, is not empty, has the manifest's sha256 and (``decode``) decodes.

    Parameters
    ----------
    clips
        What :func:`study.design.find_clips` found for the experiment.
    manifest_path
        Named in the messages.
    decode
        Also decode every frame with ffprobe (each distinct file once) and
        compare frame count and size with the manifest; ``audio_keys`` must
        have an audio track.  ``study simulate`` decodes once for all its
        sessions and lets each session skip this.
    """
    audio_keys = set(audio_keys)
    # identical files (same sha256) claimed to have the same frames and size decode once
    by_digest: dict[tuple, tuple[ClipEntry, Path, bool]] = {}
    for key, (clip, path) in clips.items():
        if not path.is_file():
            raise ToonfaceError(f"clip {clip.clip_id!r}: file {path} does not exist", path=manifest_path)
        if path.stat().st_size == 0:
            raise ToonfaceError(f"clip {clip.clip_id!r}: file {path} is empty", path=manifest_path)
        digest = file_sha256(path)
        if digest != clip.sha256:
            raise ToonfaceError(
                f"clip {clip.clip_id!r}: file {path} has sha256 {digest[:12]}..., the manifest says "
                f"{clip.sha256[:12]}... (truncated or changed since it was rendered: render it again)",
                path=manifest_path,
            )
        ident = (digest, clip.frames, clip.width, clip.height)
        seen = by_digest.get(ident)
        need_audio = key in audio_keys or (seen is not None and seen[2])
        if seen is None or (need_audio and not seen[2]):
            by_digest[ident] = (clip, path, need_audio)
    if not decode:
        return
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        list(pool.map(lambda item: _check_decodes(*item), by_digest.values()))
