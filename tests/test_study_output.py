"""common.atomic.output_folder: checked before any work, created, removed again when the work fails.

And the commands built on it: a failed ``study simulate`` leaves no folder.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from common.atomic import check_output_folder, output_folder
from common.errors import ToonfaceError
from tests.study_clips import make_clip_set, unprivileged, write_short_protocol

REPO = Path(__file__).resolve().parents[1]


def test_a_new_folder_is_created_and_removed_with_its_parents_when_the_block_fails(tmp_path):
    target = tmp_path / "a" / "b" / "c"
    with pytest.raises(RuntimeError), output_folder(target) as folder:
        assert target.is_dir() and Path(folder) == target and folder.created == tmp_path / "a"
        (target / "half.json").write_text("{")
        raise RuntimeError("the work failed")
    assert list(tmp_path.iterdir()) == []


def test_an_existing_folder_and_a_kept_one_stay(tmp_path):
    existing = tmp_path / "there"
    existing.mkdir()
    (existing / "old.csv").write_text("x")
    with pytest.raises(RuntimeError), output_folder(existing):
        raise RuntimeError
    assert (existing / "old.csv").read_text() == "x"
    with pytest.raises(RuntimeError), output_folder(tmp_path / "new") as folder:
        (tmp_path / "new" / "answer.csv").write_text("1")
        folder.keep()  # a participant's answer is in it now
        raise RuntimeError
    assert (tmp_path / "new" / "answer.csv").read_text() == "1"
    with output_folder(tmp_path / "ok"):
        pass
    assert (tmp_path / "ok").is_dir()


def test_a_folder_that_cannot_be_one_fails_before_anything_is_created(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("")
    for path, message in (
        (afile, "exists and is not a folder"),
        (afile / "x" / "y", "is a file, not a folder"),
    ):
        with pytest.raises(ToonfaceError, match=message):
            check_output_folder(path)
        with pytest.raises(ToonfaceError, match=message), output_folder(path):
            pytest.fail("the block must not run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_an_unwritable_parent_is_found_by_a_real_write(tmp_path):
    """As a user without write permission (root with CAP_DAC_OVERRIDE dropped): one line, nothing created."""
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    script = (
        "import sys\nfrom common.atomic import output_folder\nfrom common.errors import ToonfaceError\n"
        "try:\n    with output_folder(sys.argv[1]):\n        print('ran')\n"
        "except ToonfaceError as exc:\n    print(exc)\n"
    )
    try:
        for path in (locked / "new" / "deeper", locked):
            proc = subprocess.run(
                unprivileged([sys.executable, "-c", script, str(path)]),
                cwd=REPO,
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert proc.returncode == 0, proc.stderr
            assert proc.stdout.startswith(f"{path}: output folder") and "not writable" in proc.stdout
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o755)


def test_a_failed_simulate_leaves_no_folder(tmp_path):
    manifest = make_clip_set(tmp_path / "clips", ["artist", "hmm"], frames=4, fps=24.0)
    protocol = write_short_protocol(tmp_path / "protocol.toml")
    out = tmp_path / "new" / "responses"
    # every session through a window on a display that is not there: each child fails its display
    # check after the folder was made, so nothing is written into it
    env = {**os.environ, "DISPLAY": ":987"}
    proc = subprocess.run(
        [sys.executable, "-m", "study", "simulate", "--protocol", str(protocol), "--clips", str(manifest),
         "--out", str(out), "--participants", "2", "--female", "1", "--window-participants", "2"],
        cwd=REPO, capture_output=True, text=True, timeout=120, env=env,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("toonface: error:")]
    assert len(errors) == 1 and "2 simulated session(s) failed" in errors[0] and "display" in errors[0]
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "new").exists()
