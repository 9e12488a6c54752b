"""`toonface analyze` on bad input: one line naming the file and what is wrong, exit 2, nothing left behind.

Run as processes (``python -m analysis``), so a traceback anywhere -- pandera's
``SchemaErrors``, a ``PermissionError`` -- shows in stderr and fails the test.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.fixed_means import simulate_responses
from tests.study_clips import unprivileged

REPO = Path(__file__).resolve().parents[1]
DESIGN = ["--within", "condition,emotion", "--between", "sex"]


def analyze(*args: str, as_user: bool = False) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "analysis", *args]
    return subprocess.run(
        unprivileged(cmd) if as_user else cmd, cwd=REPO, capture_output=True, text=True, timeout=120
    )


def one_line(proc: subprocess.CompletedProcess, *fragments: str) -> str:
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("toonface: error:")]
    assert len(errors) == 1, proc.stderr
    for f in fragments:
        assert f in errors[0], errors[0]
    return errors[0]


@pytest.fixture(scope="module")
def responses(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("resp") / "responses.csv"
    simulate_responses(seed=2).to_csv(path, index=False)
    return path


def test_a_response_file_whose_last_row_is_cut_off(responses, tmp_path):
    cut = tmp_path / "cut.csv"
    data = responses.read_bytes()
    cut.write_bytes(data[: len(data) - 40])  # a session killed in the middle of its last answer
    n_lines = cut.read_bytes().count(b"\n") + 1
    out = tmp_path / "tables"
    line = one_line(analyze("tables", str(cut), "--experiment", "unrefined", "--out", str(out)), str(cut))
    assert f"line {n_lines} is cut short" in line and "--resume" in line
    assert not out.exists()


def test_a_nan_rating_given_to_anova(responses, tmp_path):
    df = simulate_responses(seed=2)
    df.loc[5, "rating"] = float("nan")
    path = tmp_path / "nan.csv"
    df.to_csv(path, index=False)
    one_line(analyze("anova", str(path), *DESIGN), str(path), "line 7 column 'rating'", "is empty")
    one_line(analyze("posthoc", str(path), *DESIGN, "--effect", "condition"), "line 7")


def test_too_few_participants_name_them_and_their_file(responses, tmp_path):
    df = simulate_responses(seed=2)
    one = tmp_path / "one.csv"
    df[df.participant == "P01"].to_csv(one, index=False)
    out = tmp_path / "tables"
    line = one_line(analyze("tables", str(one), "--experiment", "unrefined", "--out", str(out)))
    assert "1 participant(s) cannot estimate an error term: P01 (" + str(one) + ")" in line
    assert not out.exists()
    # two participants of two sexes: two groups, no error degree of freedom left
    two = tmp_path / "two.csv"
    sexes = df.groupby("participant")["sex"].first()
    pick = [sexes[sexes == "female"].index[0], sexes[sexes == "male"].index[0]]
    df[df.participant.isin(pick)].to_csv(two, index=False)
    line = one_line(analyze("anova", str(two), *DESIGN, "--where", "question=appealing"))
    assert all(p in line for p in pick) and str(two) in line and "2 group(s)" in line


def test_an_unwritable_or_impossible_out_folder(responses, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    afile = tmp_path / "afile"
    afile.write_text("")
    try:
        for out in (locked / "tables", locked):
            proc = analyze(
                "tables", str(responses), "--experiment", "unrefined", "--out", str(out), as_user=True
            )
            one_line(proc, str(out), "not writable")
            proc = analyze("figures", str(responses), "--out", str(out), as_user=True)
            one_line(proc, str(out), "not writable")
        one_line(
            analyze("anova", str(responses), *DESIGN, "--out", str(locked / "a.json"), as_user=True), "locked"
        )
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o755)
    one_line(
        analyze("tables", str(responses), "--experiment", "unrefined", "--out", str(afile)), "not a folder"
    )
    one_line(
        analyze("tables", str(responses), "--experiment", "unrefined", "--out", str(afile / "t")), "is a file"
    )


def test_failed_tables_and_figures_leave_no_empty_folder(tmp_path):
    df = simulate_responses(seed=2)
    df.loc[3, "rating"] = 9
    bad = tmp_path / "bad.csv"
    df.to_csv(bad, index=False)
    for cmd in ("tables", "figures"):
        out = tmp_path / cmd / "nested"
        one_line(analyze(cmd, str(bad), "--experiment", "unrefined", "--out", str(out)), "rating")
        assert not (tmp_path / cmd).exists()
    existing = tmp_path / "existing"
    existing.mkdir()
    one_line(analyze("tables", str(bad), "--experiment", "unrefined", "--out", str(existing)), "rating")
    assert existing.is_dir() and list(existing.iterdir()) == []  # a folder that was there stays
