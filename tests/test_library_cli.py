"""``toonface library build|info`` (curves.library_cli): outputs, statistics, and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from common.errors import run_cli
from curves.library import read_library
from curves.library_cli import main
from tests.test_library import REPO_ROOT, face_doc


def run(argv, capsys):
    code = run_cli(main, [str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def faces(tmp_path):
    paths = []
    for stem in ("1f600", "1f620"):
        p = tmp_path / f"{stem}.json"
        p.write_text(json.dumps(face_doc()))
        paths.append(p)
    return paths


def test_build_writes_the_library_and_its_statistics(tmp_path, faces, capsys):
    out, stats = tmp_path / "lib.json", tmp_path / "stats.json"
    code, printed, err = run(["build", *faces, "--out", out, "--stats", stats], capsys)
    assert code == 0 and err == ""
    assert f"2 Lottie files -> {out}: 2 takes" in printed and "2 faces, " in printed
    db = read_library(out)
    assert [tk.meta["emotion"] for tk in db.takes] == ["happiness", "anger"]
    head = json.loads(out.read_text())
    assert head["mapping"] == "noto-arkit" and head["credit"].startswith("Noto Emoji Animation by Google")
    s = json.loads(stats.read_text())
    assert s["faces"] == 2 and s["per_channel"]["jawOpen"]["faces"] == 2 and s["library"] == str(out)
    code, printed, _ = run(["info", out], capsys)
    assert code == 0 and "2 faces, " in printed and "jawOpen" in printed
    code, printed, _ = run(["info", out, "--json"], capsys)
    assert code == 0 and json.loads(printed)["keys"] == s["keys"]


def _only(tmp_path):
    return sorted(p.name for p in tmp_path.iterdir())


@pytest.mark.parametrize(
    "case",
    [
        "unkeyed",
        "no layer",
        "unmatched",
        "channel",
        "expression",
        "suffix",
        "folder",
        "not json",
        "not a library",
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, faces, capsys, case):
    out = tmp_path / "lib.json"
    argv = ["build", *faces, "--out", out]
    mapping = tmp_path / "m.toml"
    rule = '[[rule]]\nchannel = "{c}"\n{layer}\nfeature = "{f}"\n'
    named = "1f600.json"
    if case == "unkeyed":
        still = tmp_path / "still.json"
        still.write_text(json.dumps({"fr": 30, "layers": [{"nm": "mouth", "ks": {}}]}))
        argv, named = ["build", still, "--out", out], "still.json"
    elif case == "no layer":
        mapping.write_text(rule.format(c="jawOpen", layer='layer = "nose"', f="path.height"))
        argv += ["--mapping", mapping]
    elif case == "unmatched":
        mapping.write_text(rule.format(c="jawOpen", layer='layer_match = "nose"', f="path.height"))
        argv, named = [*argv, "--mapping", mapping], "m.toml"
    elif case == "channel":
        mapping.write_text(rule.format(c="jawOpn", layer='layer_match = "mouth"', f="path.height"))
        argv, named = [*argv, "--mapping", mapping], "m.toml"
    elif case == "expression":
        doc = face_doc()
        doc["layers"][3]["shapes"][0]["it"][0]["ks"]["x"] = "$bm_rt = 1;"
        faces[0].write_text(json.dumps(doc))
    elif case == "suffix":
        argv, named = ["build", *faces, "--out", tmp_path / "lib.anim"], "lib.anim"
    elif case == "folder":
        argv, named = ["build", *faces, "--out", tmp_path / "no" / "lib.json"], "no"
    elif case == "not json":
        faces[1].write_text("{")
        named = "1f620.json"
    elif case == "not a library":
        argv, named = ["info", faces[0]], "1f600.json"
    before = _only(tmp_path)
    code, printed, err = run(argv, capsys)
    assert code == 2 and printed == ""
    assert err.count("\n") == 1 and err.startswith("toonface: error: ") and named in err, err
    assert _only(tmp_path) == before  # no library, no temporary file


def test_python_dash_m_runs_the_same_cli(tmp_path, faces):
    out = tmp_path / "lib.json"
    ok = subprocess.run(
        [sys.executable, "-m", "curves.library_cli", "build", *map(str, faces), "--out", str(out)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0 and out.is_file(), ok.stderr
    bad = subprocess.run(
        [sys.executable, "-m", "curves.library_cli", "build", "--out", str(out)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "(see --help)" in bad.stderr


def test_help_names_the_command(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0 and "usage: toonface library" in capsys.readouterr().out
