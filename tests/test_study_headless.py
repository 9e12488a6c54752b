"""Simulated participants without a window: the same trial loop, schedule and store as through the window.

`study simulate` sends ``[simulation] window_participants`` (default one per
group) through the real PsychoPy window and runs the others headless; both
kinds of session are checked here against the rating model and against each
other.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from data_schema.responses import read_responses
from study.simulate import SimulatedPerson, window_people
from tests.study_clips import make_clip_set, write_short_protocol
from tests.test_study_session import expected_rows, observed_rows

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    root = tmp_path_factory.mktemp("headless")
    manifest = make_clip_set(root / "clips", ["artist", "hmm", "hmm-refined"], frames=8, fps=24.0)
    protocol = write_short_protocol(root / "protocol.toml")
    return root, protocol, manifest


def study(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [sys.executable, "-m", "study", *args], cwd=REPO, capture_output=True, text=True, timeout=240, env=env
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc


def no_display_env(tmp_path: Path) -> dict[str, str]:
    """No DISPLAY and no Xvfb on PATH (only ffmpeg/ffprobe): a window or an X server cannot happen."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ("ffmpeg", "ffprobe"):
        (bin_dir / tool).symlink_to(subprocess.check_output(["which", tool], text=True).strip())
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["PATH"] = str(bin_dir)
    return env


def test_window_people_cover_every_group_first():
    people = [SimulatedPerson(f"S0{i}", "male", 20, 1 + i % 2) for i in range(1, 6)]  # groups 2,1,2,1,2
    assert window_people(people, None) == {"S01", "S02"}  # one per group
    assert window_people(people, 3) == {"S01", "S02", "S03"}
    assert window_people(people, 0) == set()
    assert window_people(people, 99) == {p.participant for p in people}


def test_a_headless_session_gives_the_windowed_answers_without_any_display(kit, tmp_path):
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    common = ["--protocol", str(protocol), "--clips", str(manifest), "--out", str(out), "--sex", "female"]
    study(
        "run",
        "--simulate",
        "--headless",
        *common,
        "--participant",
        "H01",
        "--age",
        "22",
        env=no_display_env(tmp_path),
    )
    df = read_responses(out / "data" / "study-toonface_subject-H01_session-1_data.csv")
    assert observed_rows(df) == expected_rows(protocol, manifest, "H01", 1)
    assert df.software.str.endswith(";presenter=headless").all()
    assert (df.dropped_frames == 0).all() and (df.rt >= 0).all() and df.onset.is_monotonic_increasing
    frames = out / "frames" / "study-toonface_subject-H01_session-1_frames.csv"
    assert frames.read_text().splitlines() == ["trial,playback,clip_id,clip_frame,flip_time,dropped"]


@pytest.mark.display
def test_simulate_sends_one_per_group_through_the_window_and_the_rest_headless(kit, tmp_path):
    if not os.environ.get("DISPLAY"):
        pytest.skip("no display (run under xvfb-run)")
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    common = ["--protocol", str(protocol), "--clips", str(manifest), "--out", str(out)]
    proc = study("simulate", *common, "--participants", "5", "--female", "2", "-j", "2")
    how = {
        ln.split()[3]: ln.rstrip(")").split(", ")[-1] for ln in proc.stderr.splitlines() if " done (" in ln
    }
    assert sorted(how.values()) == ["headless"] * 3 + ["window"] * 2, proc.stderr
    groups = {}
    for path in sorted((out / "data").glob("*_session-1_data.csv")):
        df = read_responses(path)
        person, group = df.participant[0], int(df.group[0])
        assert observed_rows(df) == expected_rows(protocol, manifest, person, group)
        headless = df.software.str.endswith("presenter=headless").all()
        assert headless == (how[person] == "headless")
        assert df.software.str.contains("psychopy=2026").all()
        groups.setdefault(how[person], set()).add(group)
    assert groups["window"] == {1, 2}  # every group went through the real window
    # refined, window_participants 0 from the protocol: no display and no Xvfb needed
    zero = tmp_path / "zero.toml"
    zero.write_text(
        Path(protocol).read_text().replace("[simulation]\n", "[simulation]\nwindow_participants = 0\n")
    )
    refined = [
        "--protocol",
        str(zero),
        "--clips",
        str(manifest),
        "--out",
        str(out),
        "--experiment",
        "refined",
    ]
    proc = study("simulate", *refined, env=no_display_env(tmp_path))
    assert "headless)" in proc.stderr and "window)" not in proc.stderr
    (path,) = (out / "data").glob("*_session-2_data.csv")
    df = read_responses(path)
    assert observed_rows(df) == expected_rows(
        protocol, manifest, df.participant[0], int(df.group[0]), "refined", exp1=df.participant[0]
    )
