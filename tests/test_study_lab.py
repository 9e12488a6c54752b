"""A real participant's session, real X key events (XTEST, as xdotool sends them), a private Xvfb.

What a new user found by hand, checked on every run: the "loading" screen is
up within 1 s of the window; a waiting screen costs under 10 % of a core
(it spun at 100 %); ESC + N during a clip shows it again with a new playback
id, ESC + N on a rating screen goes back to it; the number row and the
keypad both answer; block 3's sound plays through the ``sounddevice``
backend on an ALSA null device chosen by name; every key pressed is the
rating on disk.

xdotool finds and focuses the window; the keys go through XTEST directly
(:class:`XKeys`, what ``xdotool key`` calls): ``xdotool key KP_3`` toggles
NumLock around each keypad key and under Xvfb loses every other one.
"""

from __future__ import annotations

import csv
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from data_schema.responses import read_responses
from tests.study_clips import alsa_env, make_clip_set, write_short_protocol

pytestmark = pytest.mark.display
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture()
def xserver():
    if not (shutil.which("xdotool") and shutil.which("Xvfb")):
        pytest.skip("needs xdotool and Xvfb (apt-get install xdotool xvfb)")
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", "1", "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        yield f":{server.stdout.readline().strip()}"
    finally:
        server.terminate()
        server.wait(timeout=10)


class XKeys:
    """Real key presses on the X server (XTEST fake key events), one keysym at a time."""

    def __init__(self, display: str) -> None:
        import ctypes
        import ctypes.util

        self.x = x = ctypes.CDLL(ctypes.util.find_library("X11"))
        self.xtst = ctypes.CDLL(ctypes.util.find_library("Xtst"))
        x.XOpenDisplay.restype = ctypes.c_void_p
        x.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x.XStringToKeysym.restype = ctypes.c_ulong
        x.XStringToKeysym.argtypes = [ctypes.c_char_p]
        x.XKeysymToKeycode.restype = ctypes.c_ubyte
        x.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
        x.XFlush.argtypes = x.XCloseDisplay.argtypes = [ctypes.c_void_p]
        self.xtst.XTestFakeKeyEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
        for _ in range(50):  # the server may still be setting up its socket
            self.dpy = x.XOpenDisplay(display.encode())
            if self.dpy:
                break
            time.sleep(0.1)
        assert self.dpy, f"cannot open display {display}"

    def press(self, keysym: str) -> None:
        code = self.x.XKeysymToKeycode(self.dpy, self.x.XStringToKeysym(keysym.encode()))
        assert code, keysym
        self.xtst.XTestFakeKeyEvent(self.dpy, code, 1, 0)
        self.xtst.XTestFakeKeyEvent(self.dpy, code, 0, 0)
        self.x.XFlush(self.dpy)

    def close(self) -> None:
        self.x.XCloseDisplay(self.dpy)


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_a_participant_with_real_key_presses(xserver, tmp_path):
    manifest = make_clip_set(tmp_path / "clips", ["artist", "hmm"], frames=24, fps=24.0)  # 1 s clips
    protocol = write_short_protocol(tmp_path / "protocol.toml", practice=True, fixation=0.1)
    out = tmp_path / "responses"
    env = alsa_env(tmp_path, devices=True)
    env["DISPLAY"] = xserver
    cmd = [sys.executable, "-m", "study", "run", "--protocol", str(protocol), "--clips", str(manifest)]
    cmd += ["--out", str(out), "--participant", "L01", "--sex", "female", "--age", "30", "--windowed"]
    cmd += ["--window-size", "320x240", "--audio-device", "toonface_null", "--announce-screens"]
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(
        target=lambda: [lines.put((time.monotonic(), ln)) for ln in proc.stdout], daemon=True
    ).start()
    window: dict[str, float | str] = {}

    def watch() -> None:  # when the window first shows on the X server
        while proc.poll() is None and "id" not in window:
            found = subprocess.run(
                ["xdotool", "search", "--onlyvisible", "--name", "^PsychoPy$"],
                env=env,
                capture_output=True,
                text=True,
            ).stdout.split()
            if found:
                window.update(id=found[0], at=time.monotonic())
            time.sleep(0.02)

    threading.Thread(target=watch, daemon=True).start()

    keys = XKeys(xserver)
    key = keys.press

    pressed: dict[tuple[int, str], int] = {}
    seen: list[str] = []
    loading_at = None
    idle_cpu = None
    practice_ratings = 0
    escaped_clip = escaped_rating = False
    stdout_rest: list[str] = []
    deadline = time.monotonic() + 240
    try:
        while True:
            try:
                at, line = lines.get(timeout=0.5)
            except queue.Empty:
                if proc.poll() is not None:
                    break
                assert time.monotonic() < deadline, f"the session hangs; last screens: {seen[-3:]}"
                continue
            words = line.split()
            if not words or words[0] != "screen":
                stdout_rest.append(line)
                continue
            seen.append(line.strip())
            screen = words[1]
            if screen == "loading":
                loading_at = at
            elif screen == "message":
                if idle_cpu is None:  # the instructions: a participant reading, the machine idle
                    time.sleep(0.5)
                    c0, t0 = cpu_seconds(proc.pid), time.monotonic()
                    time.sleep(2.0)
                    idle_cpu = (cpu_seconds(proc.pid) - c0) / (time.monotonic() - t0)
                    assert "id" in window, "the window never showed"
                    subprocess.run(
                        ["xdotool", "windowfocus", "--sync", str(window["id"])], env=env, check=True
                    )
                    key("Num_Lock")  # on for the whole session: the keypad gives digits
                key("space")
            elif screen == "clip":
                if practice_ratings == 3 and not escaped_clip:  # the first recorded trial's clip
                    escaped_clip = True
                    key("Escape")
            elif screen == "confirm":
                key("n")
            elif screen == "rating" and len(words) == 3:  # practice: no trial number
                practice_ratings += 1
                key("4")
            elif screen == "rating":
                trial, question = int(words[2]), words[3]
                if not escaped_rating:
                    escaped_rating = True
                    key("Escape")
                    continue
                rating = 1 + (3 * trial + len(question)) % 7
                key(f"KP_{rating}" if len(pressed) % 2 else str(rating))
                pressed[(trial, question)] = rating
    finally:
        keys.close()
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)
    err = proc.stderr.read()
    assert proc.returncode == 0, err[-2000:]
    assert "complete, 16/16" in err, err
    # the loading screen within 1 s of the window; waiting costs under 10 % of a core
    assert loading_at is not None and "at" in window
    assert loading_at - float(window["at"]) < 1.0, (loading_at, window)
    print(f"idle CPU {idle_cpu:.3f}, loading {loading_at - float(window['at']):.3f} s after the window")
    assert idle_cpu < 0.10, idle_cpu
    # ESC + N: the clip again, the rating screen again
    assert seen.count("screen confirm") == 2
    df = read_responses(out / "data" / "study-toonface_subject-L01_session-1_data.csv")
    assert {(int(r.trial), r.question): int(r.rating) for r in df.itertuples()} == pressed
    assert (df.rt > 0).all() and set(df.sex) == {"female"}
    with (out / "frames" / "study-toonface_subject-L01_session-1_frames.csv").open(newline="") as fh:
        frames = list(csv.DictReader(fh))
    first = [r for r in frames if r["trial"] == "1"]
    by_playback = {p: [int(r["clip_frame"]) for r in first if r["playback"] == p] for p in ("1", "2")}
    assert 0 < len(by_playback["1"]) and max(by_playback["1"]) < 12  # stopped by ESC
    assert by_playback["2"][0] == 0 and max(by_playback["2"]) >= 20  # shown again from the start
    assert {r["playback"] for r in frames if r["trial"] != "1"} == {"1"}
    # block 3's sound: psychopy's sounddevice backend opened its stream on the null device
    assert any("Starting stream" in ln for ln in stdout_rest), stdout_rest
