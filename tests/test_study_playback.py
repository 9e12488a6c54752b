"""Clip frames reach the screen: grab the X screen during playback and compare with the clip.

The reference is independent of the player: each test clip frame has two
known solid colours (top and bottom half, :func:`tests.study_clips.frame_colours`),
encoded by ffmpeg; the grab comes from the X server (PIL ImageGrab over
XCB), i.e. what is on the screen after the flip, not what was drawn into a
back buffer.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from data_schema.clips import load_clip_manifest
from tests.study_clips import frame_colours, make_clip_set

pytestmark = pytest.mark.display

FRAMES = 10
W, H = 64, 48


@pytest.fixture(scope="module")
def win():
    if not os.environ.get("DISPLAY"):
        pytest.skip("no display (run under xvfb-run)")
    from psychopy import visual

    w = visual.Window(
        [160, 120], winType="pyglet", units="height", waitBlanking=False, pos=(0, 0), checkTiming=False
    )
    yield w
    w.close()


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clips")
    manifest, base = load_clip_manifest(make_clip_set(folder, ["artist"], ["anger"], frames=FRAMES, fps=24.0))
    entry = manifest.clips[0]
    return base / entry.path, entry


def grab_window(win) -> np.ndarray:
    from PIL import ImageGrab

    x, y = win.winHandle.get_location()
    w, h = win.size
    shot = np.asarray(ImageGrab.grab(xdisplay=None))
    return shot[y : y + int(h), x : x + int(w)].astype(int)


def halves(shot: np.ndarray, clip_height: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean colour in the middle of the top and bottom half of the centred clip."""
    h, w = shot.shape[:2]
    ch = clip_height * h
    cy, cx = h / 2, w / 2
    top = shot[int(cy - ch * 0.35) : int(cy - ch * 0.15), int(cx - 4) : int(cx + 4)]
    bottom = shot[int(cy + ch * 0.15) : int(cy + ch * 0.35), int(cx - 4) : int(cx + 4)]
    return top.reshape(-1, 3).mean(0), bottom.reshape(-1, 3).mean(0)


@pytest.mark.parametrize("realtime", [False, True])
def test_every_frame_reaches_the_screen(win, clip, realtime):
    from study.player import FramePlayer

    path, entry = clip
    player = FramePlayer(win, clip_height=0.7, realtime=realtime, frame_step=1)
    seen: list[int] = []
    errors: list[float] = []

    def on_flip(k: int) -> None:
        seen.append(k)
        top, bottom = halves(grab_window(win), 0.7)
        want_top, want_bottom = frame_colours(k, FRAMES)
        errors.append(max(np.abs(top - want_top).max(), np.abs(bottom - want_bottom).max()))

    log = player.play(path, entry, audio=False, on_flip=on_flip)
    player.close()
    assert seen == [f for f, _, _ in log.flips]
    if not realtime:
        assert seen == list(range(FRAMES))
        assert log.dropped == 0
    else:
        # the grab takes time, so frames may be dropped, but every frame is shown or counted as dropped
        assert seen[0] == 0 and seen == sorted(set(seen))
        assert len(seen) + log.dropped == FRAMES - (FRAMES - 1 - seen[-1])
    # right colours, right way up (a black frame or an upside-down texture is off by > 100)
    assert max(errors) < 12, errors


def test_frame_step_shows_every_nth_frame(win, clip):
    from study.player import FramePlayer

    path, entry = clip
    player = FramePlayer(win, realtime=False, frame_step=3)
    seen: list[int] = []
    errors: list[float] = []

    def on_flip(k: int) -> None:
        seen.append(k)
        top, _ = halves(grab_window(win), 0.7)
        errors.append(np.abs(top - frame_colours(k, FRAMES)[0]).max())

    player.play(path, entry, audio=False, on_flip=on_flip)
    player.close()
    assert seen == list(range(0, FRAMES, 3))
    assert max(errors) < 12


def test_realtime_timing_and_dropped_frames(win, clip):
    """Frames follow the clip's fps; a stall shows up as dropped frames, not as a slower clip."""
    from study.player import FramePlayer

    path, entry = clip
    player = FramePlayer(win, realtime=True)
    player.prepare(path, entry, audio=False)  # decode before timing, as a session does
    log = player.play(path, entry, audio=False)
    times = [t for _, t, _ in log.flips]
    frames = [f for f, _, _ in log.flips]
    # frame k goes up on the refresh at t0 + k / fps (to within a refresh and a little load)
    lateness = [t - times[0] - f / entry.fps for f, t in zip(frames, times, strict=True)]
    assert max(abs(x) for x in lateness) < 2 * (win.monitorFramePeriod or 1 / 60) + 0.02, lateness
    assert frames[-1] >= FRAMES - 2
    stall = {"done": False}

    def on_flip(k: int) -> None:
        if k == 2 and not stall["done"]:
            stall["done"] = True
            time.sleep(4 / entry.fps)  # miss about 4 frames

    log = player.play(path, entry, audio=False, on_flip=on_flip)
    player.close()
    shown = [f for f, _, _ in log.flips]
    assert log.dropped >= 3
    assert log.dropped == sum(d for _, _, d in log.flips)
    assert len(shown) + log.dropped == shown[-1] + 1
