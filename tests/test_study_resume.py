"""Resuming a session: the same person only, details from the file, playback ids, complete ones left alone.

Sessions run as ``python -m study run --simulate`` (the real window under
Xvfb); the files are checked against the schedule rebuilt here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from data_schema.responses import RESPONSE_COLUMNS, read_responses
from tests.study_clips import display_kit
from tests.test_study_session import expected_rows, observed_rows

pytestmark = pytest.mark.display
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    return display_kit(tmp_path_factory, "resume")


def study(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "study", *args], cwd=REPO, capture_output=True, text=True, timeout=180, env=env
    )


def run_args(protocol, manifest, out, participant, *extra: str) -> list[str]:
    return [
        "run", "--simulate", "--protocol", str(protocol), "--clips", str(manifest), "--out", str(out),
        "--participant", participant, *extra,
    ]  # fmt: skip


def data_file(out: Path, participant: str) -> Path:
    return out / "data" / f"study-toonface_subject-{participant}_session-1_data.csv"


def frame_rows(out: Path, participant: str) -> list[dict]:
    import csv

    path = out / "frames" / f"study-toonface_subject-{participant}_session-1_frames.csv"
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_resume_refuses_another_person_and_takes_the_details_from_the_file(kit, tmp_path):
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    who = ("--sex", "female", "--age", "23")
    proc = study(*run_args(protocol, manifest, out, "R01", *who, "--quit-at", "4"))
    assert "quit by participant, 3/16" in proc.stderr, proc.stderr
    path = data_file(out, "R01")
    before = path.read_bytes()
    for extra, message in (
        (("--sex", "male"), "recorded with sex 'female', not 'male' (--sex)"),
        (("--sex", "female", "--age", "40"), "recorded with age 23, not 40 (--age)"),
        (("--sex", "female", "--group", "2"), "recorded with group 1, not 2 (--group)"),
    ):
        proc = study(*run_args(protocol, manifest, out, "R01", *extra, "--resume"))
        assert proc.returncode == 2, proc.stderr
        errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("toonface: error:")]
        assert len(errors) == 1 and message in errors[0] and str(path) in errors[0], proc.stderr
        assert path.read_bytes() == before  # nothing written
    # --resume without sex or age: the ones on file
    proc = study(*run_args(protocol, manifest, out, "R01", "--resume"))
    assert "complete, 16/16" in proc.stderr, proc.stderr
    df = read_responses(path)
    assert set(df.sex) == {"female"} and set(df.age) == {23} and set(df.group) == {1}
    assert observed_rows(df) == expected_rows(protocol, manifest, "R01", 1)


def test_resume_of_a_complete_session_exits_0_without_a_window(kit, tmp_path):
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    assert "complete, 16/16" in study(*run_args(protocol, manifest, out, "R02", "--sex", "male")).stderr
    before = data_file(out, "R02").read_bytes()
    # no display at all: a window could not even be tried; psychopy is never imported
    script = (
        "import sys\nfrom common.errors import run_cli\nfrom study.cli import main\n"
        "code = run_cli(main, sys.argv[1:])\nprint(code, 'psychopy' in sys.modules)\n"
    )
    headless = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    argv = run_args(protocol, manifest, out, "R02", "--resume")
    proc = subprocess.run(
        [sys.executable, "-c", script, *argv],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=headless,
        timeout=60,
    )
    assert proc.stdout.split() == ["0", "False"], proc.stderr
    assert "already complete, nothing to do" in proc.stderr and "16/16" in proc.stderr
    assert data_file(out, "R02").read_bytes() == before


def test_playback_ids_tell_a_repeated_trials_frames_apart(kit, tmp_path):
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    who = ("--sex", "female", "--age", "23")
    # ESC at the 5th rating: trial 1 (3 answers) and trial 2's first answer are on disk
    assert (
        "quit by participant, 4/16"
        in study(*run_args(protocol, manifest, out, "R03", *who, "--quit-at", "5")).stderr
    )
    # resumed: trial 2's clip is shown again for its 2 open questions, then ESC during trial 3's clip
    proc = study(*run_args(protocol, manifest, out, "R03", "--resume", "--quit-at-clip", "2"))
    assert "quit by participant, 6/16" in proc.stderr, proc.stderr
    proc = study(*run_args(protocol, manifest, out, "R03", "--resume"))
    assert "complete, 16/16" in proc.stderr, proc.stderr
    playbacks: dict[tuple[int, int], list[int]] = {}
    for r in frame_rows(out, "R03"):
        playbacks.setdefault((int(r["trial"]), int(r["playback"])), []).append(int(r["clip_frame"]))
    # every shown frame of the model's frame_step 2: 0, 2, 4, 6; the ESC'd playback stopped after one frame
    assert playbacks.pop((2, 1)) == playbacks.pop((2, 2)) == [0, 2, 4, 6]
    assert playbacks.pop((3, 1)) == [0] and playbacks.pop((3, 2)) == [0, 2, 4, 6]
    assert playbacks == {(t, 1): [0, 2, 4, 6] for t in (1, 4, 5, 6, 7, 8)}
    df = read_responses(data_file(out, "R03"))
    assert observed_rows(df) == expected_rows(protocol, manifest, "R03", 1)


def test_a_start_killed_before_its_first_answer_blocks_nothing(kit, tmp_path):
    """What SIGKILL during the start leaves (a header-only session file) is taken over without --resume."""
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    path = data_file(out, "R04")
    path.parent.mkdir(parents=True)
    path.write_text(",".join(RESPONSE_COLUMNS) + "\n")
    (out / "dataset_description.json").write_text(json.dumps({"name": "x"}))
    proc = study(*run_args(protocol, manifest, out, "R04", "--sex", "other", "--age", "30"))
    assert "complete, 16/16" in proc.stderr, proc.stderr
    assert set(read_responses(path).sex) == {"other"}


def test_a_session_quit_before_its_first_answer_leaves_nothing(kit, tmp_path):
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    proc = study(*run_args(protocol, manifest, out, "R05", "--sex", "male", "--quit-at", "1"))
    assert "quit by participant, 0/16" in proc.stderr, proc.stderr
    assert not out.exists()
