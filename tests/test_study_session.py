"""Whole sessions of the real experiment under Xvfb, driven by simulated participants.

Each session runs as its own process (``python -m study run --simulate``,
as ``toonface study simulate`` runs them); the response CSV is checked row by
row against the schedule rebuilt here from the same protocol.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from data_schema.clips import load_clip_manifest
from data_schema.responses import RESPONSE_COLUMNS, read_responses
from study.config import load_study_config
from study.design import build_schedule, find_clips
from study.observer import load_observer
from study.simulate import default_properties
from tests.study_clips import display_kit, make_clip_set, write_short_protocol

pytestmark = pytest.mark.display
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    return display_kit(tmp_path_factory, "session", ["artist", "hmm", "hmm-refined"], practice=True)


def study(*args: str, check: bool = True, env: dict | None = None) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [sys.executable, "-m", "study", *args], cwd=REPO, capture_output=True, text=True, timeout=120, env=env
    )
    if check and proc.returncode != 0:
        raise AssertionError(proc.stderr[-2000:])
    return proc


def run_args(protocol, manifest, out, participant="P01", *extra: str) -> list[str]:
    return [
        "run", "--simulate", "--protocol", str(protocol), "--clips", str(manifest), "--out", str(out),
        "--participant", participant, "--sex", "female", "--age", "23", *extra,
    ]  # fmt: skip


def expected_rows(protocol, manifest, participant, group, experiment="unrefined", exp1=None):
    spec = load_study_config(protocol)
    m, base = load_clip_manifest(manifest)
    clips = find_clips(spec.study, m, base, experiment)
    schedule = build_schedule(spec.study, clips, participant, group, experiment)
    observer = load_observer(spec.simulation.model, default_properties(manifest))
    rows = []
    for t in schedule.trials:
        for q in t.questions:
            rating = observer.rating(
                spec.study.resolved_seed(), exp1 or participant, experiment, t.trial, t.clip_id, q
            )
            rows.append(
                (t.block, t.trial, t.repetition, t.clip_id, t.condition, t.emotion, t.example, q, rating)
            )
    return rows


def observed_rows(df):
    cols = [
        "block",
        "trial",
        "repetition",
        "clip_id",
        "condition",
        "emotion",
        "example",
        "question",
        "rating",
    ]
    return [tuple(r) for r in df[cols].itertuples(index=False)]


def test_session_rows_follow_the_schedule(setup):
    root, protocol, manifest = setup
    out = root / "responses"
    proc = study(*run_args(protocol, manifest, out, "P01", "--group", "2"))
    assert "complete, 16/16" in proc.stderr
    files = list((out / "data").glob("*.csv"))
    assert [f.name for f in files] == ["study-toonface_subject-P01_session-1_data.csv"]
    df = read_responses(files[0])
    assert tuple(df.columns) == RESPONSE_COLUMNS
    assert observed_rows(df) == expected_rows(protocol, manifest, "P01", 2)
    assert set(df.participant) == {"P01"} and set(df.exp1_participant) == {"P01"}
    assert set(df.sex) == {"female"} and set(df.age) == {23} and set(df.group) == {2}
    assert set(df.experiment) == {"unrefined"}
    assert (df.rt >= 0).all() and (df.response_time >= df.onset).all()
    assert df.onset.is_monotonic_increasing
    assert (df.dropped_frames == 0).all()
    assert df.software.str.contains("psychopy=2026").all()
    # group 2 sees happiness first
    assert set(df[df.block == 1].emotion) == {"happiness"}
    # psych-DS description lists exactly the columns
    desc = json.loads((out / "dataset_description.json").read_text())
    assert desc["@type"] == "Dataset"
    assert [v["name"] for v in desc["variableMeasured"]] == list(RESPONSE_COLUMNS)
    # every clip shown with every 2nd frame (model frame_step = 2), flip times logged
    frames = (out / "frames" / "study-toonface_subject-P01_session-1_frames.csv").read_text().splitlines()
    per_trial = {}
    assert frames[0] == "trial,playback,clip_id,clip_frame,flip_time,dropped"
    for line in frames[1:]:
        trial, playback, _, frame, t, dropped = line.split(",")
        per_trial.setdefault(int(trial), []).append(int(frame))
        assert float(t) > 1e9 and dropped == "0" and playback == "1"
    assert per_trial == {t: [0, 2, 4, 6] for t in range(1, 9)}


def test_duplicate_id_and_bad_input_fail_before_any_window(setup, tmp_path):
    root, protocol, manifest = setup
    out = root / "responses-bad"
    study(*run_args(protocol, manifest, out, "P09"))
    before = (out / "data" / "study-toonface_subject-P09_session-1_data.csv").read_bytes()
    broken = Path(manifest).parent / "broken.json"  # paths are relative to the manifest
    m = json.loads(Path(manifest).read_text())
    m["clips"][3]["path"] = "gone.mp4"
    broken.write_text(json.dumps(m))
    bad_protocol = tmp_path / "bad.toml"
    bad_protocol.write_text("[study]\nrepetitions = -1\n")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[study]\nblock_order = 2\n")
    cases = {
        "duplicate": (run_args(protocol, manifest, out, "P09"), "already has session 1"),
        "slash": (run_args(protocol, manifest, out, "../P10"), "participant id"),
        "missing file": (run_args(protocol, broken, out, "P11"), "gone.mp4 does not exist"),
        "bad value": (run_args(bad_protocol, manifest, out, "P12"), "repetitions"),
        "unknown key": (run_args(unknown, manifest, out, "P13"), "block_order"),
    }
    # one process for all cases: each must fail with one line and exit 2 before psychopy is imported
    script = (
        "import json, sys\nfrom common.errors import run_cli\nfrom study.cli import main\n"
        "out = {}\nfor name, argv in json.loads(sys.argv[1]).items():\n"
        "    out[name] = (run_cli(main, argv), 'psychopy' in sys.modules)\nprint(json.dumps(out))\n"
    )
    argvs = {k: v[0] for k, v in cases.items()}
    proc = subprocess.run(
        [sys.executable, "-c", script, json.dumps(argvs)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    results = json.loads(proc.stdout)
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("toonface: error:")]
    assert len(errors) == len(cases), proc.stderr
    for (name, (_, message)), line in zip(cases.items(), errors, strict=True):
        assert results[name] == [2, False], name
        assert message in line, (name, line)
    assert (out / "data" / "study-toonface_subject-P09_session-1_data.csv").read_bytes() == before
    assert not list((out / "data").glob("*P1[0-3]*"))


def test_escape_quits_cleanly_and_resume_completes(setup):
    root, protocol, manifest = setup
    out = root / "responses-quit"
    proc = study(*run_args(protocol, manifest, out, "P02", "--quit-at", "8"))
    assert "quit by participant, 4/16" in proc.stderr  # rating screen 8 = practice (3) + 4 answers + ESC
    path = out / "data" / "study-toonface_subject-P02_session-1_data.csv"
    assert len(read_responses(path)) == 4
    # without --resume the id is refused; with it the session completes where it stopped
    assert study(*run_args(protocol, manifest, out, "P02"), check=False).returncode == 2
    # resumed, then ESC during the 2nd clip of this run: trial 2's clip replays for its 2 open
    # questions, trial 3's clip is cut short, nothing of trial 3 is recorded
    proc = study(*run_args(protocol, manifest, out, "P02", "--resume", "--quit-at-clip", "2"))
    assert "quit by participant, 6/16" in proc.stderr
    assert list(read_responses(path).trial) == [1, 1, 1, 2, 2, 2]
    proc = study(*run_args(protocol, manifest, out, "P02", "--resume"))
    assert "complete, 16/16" in proc.stderr
    df = read_responses(path)
    assert observed_rows(df) == expected_rows(protocol, manifest, "P02", 1)
    assert not df.duplicated(["trial", "question"]).any()


def test_simulate_both_experiments_in_parallel(setup):
    root, protocol, manifest = setup
    out = root / "responses-sim"
    common = ["--protocol", str(protocol), "--clips", str(manifest), "--out", str(out)]
    study("simulate", *common, "--participants", "2", "--female", "1", "-j", "2")
    sessions = {}
    for path in sorted((out / "data").glob("*_session-1_data.csv")):
        df = read_responses(path)
        sessions[df.participant[0]] = df
        assert observed_rows(df) == expected_rows(protocol, manifest, df.participant[0], int(df.group[0]))
    assert sorted(sessions) == ["S01", "S02"]
    assert sorted(int(df.group[0]) for df in sessions.values()) == [1, 2]
    assert sorted(df.sex[0] for df in sessions.values()) == ["female", "male"]
    # refined: the protocol asks for 1 participant, 0 female, drawn from experiment 1;
    # run without a display: simulate starts (and stops) its own Xvfb
    headless = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    study("simulate", *common, "--experiment", "refined", env=headless)
    refined = list((out / "data").glob("*_session-2_data.csv"))
    assert len(refined) == 1
    df = read_responses(refined[0])
    person = df.participant[0]
    assert sessions[person].sex[0] == "male"
    assert set(df.exp1_participant) == {person} and set(df.experiment) == {"refined"}
    assert set(df.condition) == {"hmm-refined"}
    assert observed_rows(df) == expected_rows(protocol, manifest, person, int(df.group[0]), "refined")
    # a second run without --resume is refused; with it, complete sessions are left alone
    proc = study("simulate", *common, "--participants", "2", "--female", "1", check=False)
    assert proc.returncode == 2 and "already exists" in proc.stderr
    stamp = {p: p.stat().st_mtime_ns for p in (out / "data").glob("*.csv")}
    study("simulate", *common, "--participants", "2", "--female", "1", "--resume")
    assert {p: p.stat().st_mtime_ns for p in (out / "data").glob("*.csv")} == stamp


def test_paper_session_of_240_answers_takes_under_30s(setup, tmp_path):
    """The full experiment-1 schedule (20 clips, 3 repetitions) with tiny clips, simulated."""
    manifest = make_clip_set(
        tmp_path / "clips", ["artist", "mocap", "distance", "sax", "hmm"], examples=2, frames=12, fps=24.0
    )
    protocol = tmp_path / "paper.toml"
    protocol.write_text("[study]\nfullscreen = false\n", encoding="utf-8")
    out = tmp_path / "responses"
    t0 = time.perf_counter()
    proc = study(*run_args(protocol, manifest, out, "P01", "--window-size", "320x240"))
    elapsed = time.perf_counter() - t0
    assert "complete, 240/240" in proc.stderr
    df = read_responses(out / "data" / "study-toonface_subject-P01_session-1_data.csv")
    assert observed_rows(df) == expected_rows(protocol, manifest, "P01", 1)
    assert elapsed < 30, elapsed


def test_realtime_session_with_simulated_keys(setup, tmp_path):
    """The participant's path: vsync'ed flips, fixation time, every frame at the clip's fps."""
    _, _, manifest = setup
    protocol = write_short_protocol(tmp_path / "rt.toml", practice=False, fixation=0.1, audio_blocks=[])
    out = tmp_path / "responses"
    t0 = time.perf_counter()
    study(*run_args(protocol, manifest, out, "P03", "--realtime"))
    elapsed = time.perf_counter() - t0
    df = read_responses(out / "data" / "study-toonface_subject-P03_session-1_data.csv")
    assert observed_rows(df) == expected_rows(protocol, manifest, "P03", 1)
    frames = (out / "frames" / "study-toonface_subject-P03_session-1_frames.csv").read_text().splitlines()[1:]
    per_trial: dict[int, list[tuple[int, float, int]]] = {}
    for line in frames:
        trial, _, _, frame, t, dropped = line.split(",")
        per_trial.setdefault(int(trial), []).append((int(frame), float(t), int(dropped)))
    for trial, flips in per_trial.items():
        shown = [f for f, _, _ in flips]
        # every frame is either shown or counted as dropped in the response rows
        dropped = int(df[df.trial == trial].dropped_frames.iloc[0])
        assert dropped == sum(d for _, _, d in flips)
        assert len(shown) + dropped == shown[-1] + 1
        # the clip takes its duration: 8 frames at 24 fps
        assert flips[-1][1] - flips[0][1] == pytest.approx(7 / 24, abs=0.1)
    # the fixation cross (0.1 s) stands between a trial's last answer and the next clip's first frame
    last_answer = df.groupby("trial").response_time.max()
    for trial in sorted(per_trial)[1:]:
        gap = per_trial[trial][0][1] - last_answer[trial - 1]
        assert gap >= 0.1 - 1 / 60, (trial, gap)
    assert elapsed > 8 * (0.1 + 7 / 24)  # real time really passed
