"""`toonface study run` checks everything before it writes or shows anything; a failed start can be retried.

One test per check: the display, the audio device, the clips (truncated, wrong
sha256, undecodable, wrong frame count, empty), the protocol and the output
folder.  Each failure must be one line and exit 2, leave no file or folder
behind, and the same command with the cause fixed must run the session.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from data_schema.responses import read_responses
from tests.study_clips import alsa_env, display_kit, unprivileged

pytestmark = pytest.mark.display
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    return display_kit(tmp_path_factory, "preflight")


def study(*args: str, env: dict | None = None, as_user: bool = False) -> subprocess.CompletedProcess:
    """``python -m study ARGS``; ``as_user``: without root's power to write anywhere."""
    cmd = [sys.executable, "-m", "study", *args]
    cmd = unprivileged(cmd) if as_user else cmd
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=180, env=env)


def run_args(protocol, manifest, out, participant="P01", *extra: str) -> list[str]:
    return [
        "run", "--protocol", str(protocol), "--clips", str(manifest), "--out", str(out),
        "--participant", participant, "--sex", "female", "--age", "23", *extra,
    ]  # fmt: skip


def one_error(proc: subprocess.CompletedProcess, *fragments: str) -> str:
    """The run failed with exit 2 and exactly one error line (no traceback) holding every fragment."""
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("toonface: error:")]
    assert len(errors) == 1, proc.stderr
    for f in fragments:
        assert f in errors[0], errors[0]
    return errors[0]


def completes(proc: subprocess.CompletedProcess, out: Path, participant: str = "P01") -> None:
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "complete, 16/16" in proc.stderr
    assert (
        len(read_responses(out / "data" / f"study-toonface_subject-{participant}_session-1_data.csv")) == 16
    )


def without(key: str) -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != key}


def test_no_display_fails_before_anything_and_a_retry_runs(kit, tmp_path):
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    one_error(study(*run_args(protocol, manifest, out), env=without("DISPLAY")), "no display", "DISPLAY")
    assert not out.exists()
    one_error(
        study(*run_args(protocol, manifest, out), env={**os.environ, "DISPLAY": ":987"}),
        "cannot open display ':987'",
    )
    assert not out.exists()
    completes(study(*run_args(protocol, manifest, out, "P01", "--simulate")), out)


def test_no_audio_device_fails_before_anything_and_a_retry_plays_sound(kit, tmp_path):
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    # a real participant: block 3 has sound, and this machine has no output device
    line = one_error(
        study(*run_args(protocol, manifest, out), env=alsa_env(tmp_path, devices=False)),
        "no audio output device",
        "block 3",
    )
    assert "README" in line
    assert not out.exists()
    # a device asked for by name that is not there: the message lists the devices found
    null = alsa_env(tmp_path, devices=True)
    one_error(
        study(*run_args(protocol, manifest, out, "P01", "--audio-device", "speakers"), env=null),
        "no audio output device named 'speakers'",
        "'toonface_null' (ALSA)",
    )
    assert not out.exists()
    # the retry at the participant's speed plays block 3's sound on the device chosen by name
    proc = study(
        *run_args(
            protocol, manifest, out, "P01", "--simulate", "--realtime", "--audio-device", "toonface_null"
        ),
        env=null,
    )
    completes(proc, out)
    assert "warning" not in proc.stderr.lower(), proc.stderr  # no "goes on silently"


def _clip_case(kit, tmp_path, case: str) -> Path:
    """A copy of the clip set with one clip broken as ``case`` says; returns its manifest."""
    _, _, manifest = kit
    folder = tmp_path / f"clips-{case}"
    shutil.copytree(Path(manifest).parent, folder, copy_function=shutil.copy2)
    m = json.loads((folder / "manifest.json").read_text())
    entry = next(c for c in m["clips"] if c["clip_id"] == "anger-hmm-1")
    clip = folder / entry["path"]
    data = clip.read_bytes()
    if case == "truncated":  # what killed a session after 24 answers: the file cut short
        clip.write_bytes(data[: len(data) // 2])
    elif case == "sha256":
        entry["sha256"] = "0" * 64
    elif case == "undecodable":
        clip.write_bytes(b"\x00\x00\x00\x18ftypisom" + bytes(range(256)) * 40)
        import hashlib

        entry["sha256"] = hashlib.sha256(clip.read_bytes()).hexdigest()
    elif case == "frames":
        entry["frames"] = 9
    elif case == "empty":
        clip.write_bytes(b"")
    (folder / "manifest.json").write_text(json.dumps(m))
    return folder / "manifest.json"


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("truncated", "truncated or changed since it was rendered"),
        ("sha256", "the manifest says 000000000000"),
        ("undecodable", "does not decode"),
        ("frames", "8 frames decode, the manifest says 9"),
        ("empty", "is empty"),
    ],
)
def test_a_bad_clip_fails_before_anything(kit, tmp_path, case, message):
    _, protocol, _ = kit
    manifest = _clip_case(kit, tmp_path, case)
    out = tmp_path / "responses"
    line = one_error(study(*run_args(protocol, manifest, out, "P01", "--simulate")), message)
    assert "'anger-hmm-1'" in line and ("anger-hmm-1.mp4" in line or "manifest.json" in line)
    assert not out.exists()


def test_a_fixed_clip_set_is_retried_at_once(kit, tmp_path):
    _, protocol, good = kit
    manifest = _clip_case(kit, tmp_path, "truncated")
    out = tmp_path / "responses"
    one_error(study(*run_args(protocol, manifest, out, "P01", "--simulate")), "sha256")
    shutil.copy2(Path(good).parent / "anger-hmm-1.mp4", manifest.parent / "anger-hmm-1.mp4")  # re-rendered
    completes(study(*run_args(protocol, manifest, out, "P01", "--simulate")), out)


def test_protocol_and_output_folder_errors_fail_before_psychopy(kit, tmp_path):
    """Unknown top-level keys (as `protocol run` refuses them), other tables' keys, --out a file."""
    _, protocol, manifest = kit
    top = tmp_path / "top.toml"
    top.write_text("participants = 18\n" + Path(protocol).read_text())  # belongs in [simulation]
    render = tmp_path / "render.toml"
    render.write_text(Path(protocol).read_text() + "\n[render]\nwidht = 640\n")
    afile = tmp_path / "afile"
    afile.write_text("")
    cases = {
        "top-level key": (run_args(top, manifest, tmp_path / "o1"), "participants: unknown key"),
        "other table": (run_args(render, manifest, tmp_path / "o2"), "render.widht: unknown key"),
        "out is a file": (run_args(protocol, manifest, afile), "exists and is not a folder"),
        "out under a file": (run_args(protocol, manifest, afile / "x"), "is a file, not a folder"),
        "headless alone": (run_args(protocol, manifest, tmp_path / "o3", "P01", "--headless"), "--simulate"),
    }  # fmt: skip
    script = (
        "import json, sys\nfrom common.errors import run_cli\nfrom study.cli import main\n"
        "out = {}\nfor name, argv in json.loads(sys.argv[1]).items():\n"
        "    out[name] = (run_cli(main, argv), 'psychopy' in sys.modules)\nprint(json.dumps(out))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script, json.dumps({k: v[0] for k, v in cases.items()})],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    results = json.loads(proc.stdout)
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("toonface: error:")]
    assert len(errors) == len(cases) and "Traceback" not in proc.stderr, proc.stderr
    for (name, (_, message)), line in zip(cases.items(), errors, strict=True):
        assert results[name] == [2, False], name
        assert message in line, (name, line)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "render.toml", "top.toml"]


def test_an_unwritable_output_folder_is_one_line(kit, tmp_path):
    _, protocol, manifest = kit
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        for out in (locked / "responses", locked):
            proc = study(*run_args(protocol, manifest, out, "P01", "--simulate"), as_user=True)
            one_error(proc, str(out), "not writable")
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o755)


def test_a_window_that_cannot_open_leaves_nothing_behind(kit, tmp_path):
    """The one failure after the session file exists: PsychoPy's window itself (here: OpenGL 1.1)."""
    _, protocol, manifest = kit
    out = tmp_path / "responses"
    old_gl = {**os.environ, "MESA_GL_VERSION_OVERRIDE": "1.1"}
    proc = study(*run_args(protocol, manifest, out, "P01", "--simulate"), env=old_gl)
    if proc.returncode == 0:
        pytest.skip("this OpenGL driver ignores MESA_GL_VERSION_OVERRIDE")
    one_error(proc, "PsychoPy cannot open its window", "OpenGL version 2.0")
    assert not out.exists()
    completes(study(*run_args(protocol, manifest, out, "P01", "--simulate")), out)
