"""Responses survive SIGKILL: kill the experiment at random points, then --resume completes it.

The experiment prints ``saved n/N`` only after the n-th answer's fsync, so
every acknowledged answer must be on disk after the kill; the file must stay
valid against the schema and hold exactly the schedule's first answers; the
final ``--resume`` must give exactly the planned answers, none twice.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from data_schema.responses import read_responses
from tests.study_clips import make_clip_set, write_short_protocol
from tests.test_study_session import expected_rows, observed_rows, run_args

pytestmark = pytest.mark.display
REPO = Path(__file__).resolve().parents[1]
KILLS = 10


def test_sigkill_at_random_points_loses_nothing_and_resume_completes(tmp_path):
    if not os.environ.get("DISPLAY"):
        pytest.skip("no display (run under xvfb-run)")
    manifest = make_clip_set(tmp_path / "clips", ["artist", "hmm"], frames=8, fps=24.0)
    protocol = write_short_protocol(tmp_path / "protocol.toml", repetitions=3, practice=False)
    out = tmp_path / "responses"
    path = out / "data" / "study-toonface_subject-K01_session-1_data.csv"
    plan = expected_rows(protocol, manifest, "K01", 1)
    seed = int(os.environ.get("TOONFACE_KILL_SEED", time.time_ns() % 10**6))
    rng = random.Random(seed)
    kills = 0
    while kills < KILLS:
        argv = run_args(protocol, manifest, out, "K01", *(["--resume"] if path.exists() else []))
        proc = subprocess.Popen(
            [sys.executable, "-m", "study", *argv],
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        wait_acks = rng.randint(0, 2)  # 0: kill while starting up, before or at the first answer
        acked = None
        seen = 0
        while seen < wait_acks:
            line = proc.stdout.readline()
            if not line:
                break
            acked = int(line.split()[1].split("/")[0])
            seen += 1
        time.sleep(rng.uniform(0.0, 0.02) if wait_acks else rng.uniform(0.3, 2.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        proc.stdout.close()
        assert proc.returncode == -signal.SIGKILL, f"session ended before the kill (seed {seed})"
        kills += 1
        if not path.exists():
            assert acked is None
            continue
        df = read_responses(path)  # valid against the schema after every kill
        print(f"kill {kills}: {len(df)} answers on disk, {acked} acknowledged")
        if acked is not None:
            assert len(df) >= acked, f"acknowledged answer lost (seed {seed})"
        assert observed_rows(df) == plan[: len(df)], f"not a prefix of the schedule (seed {seed})"
        assert len(df) < len(plan), f"session completed before {KILLS} kills (seed {seed})"
    proc = subprocess.run(
        [sys.executable, "-m", "study", *run_args(protocol, manifest, out, "K01", "--resume")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    df = read_responses(path)
    assert observed_rows(df) == plan
    assert not df.duplicated(["trial", "question"]).any()
