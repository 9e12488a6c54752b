"""Every ``toonface`` command shares common.cli.Parser: a usage error is one line and exit 2."""

from __future__ import annotations

import pytest

from protocol.cli import COMMANDS, main


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_an_unknown_option_is_one_line_and_exit_2(command, capsys, tmp_path):
    before = set(tmp_path.iterdir())
    code = main([command, "--no-such-option", str(tmp_path / "x")])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.count("\n") == 1, err
    assert err.startswith(f"toonface: error: toonface {command}: ") and err.rstrip().endswith("(see --help)")
    assert set(tmp_path.iterdir()) == before


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_help_names_the_command(command, capsys):
    with pytest.raises(SystemExit) as stop:
        main([command, "--help"])
    assert stop.value.code == 0
    assert f"usage: toonface {command}" in capsys.readouterr().out


def test_an_unwritable_out_is_one_line_before_any_work(tmp_path):
    """render sheet, stylize --plot and protocol init where the user cannot write: exit 2, nothing left."""
    import subprocess
    import sys

    from tests.study_clips import unprivileged

    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    take = tmp_path / "take.json"
    from curves.formats import write_take
    from stylize.synthetic import performance_take

    write_take(performance_take("anger", 3, 1.0).subset(["jawOpen", "browDownLeft"]), take)
    tmp_path.chmod(0o755)
    take.chmod(0o644)
    runs = [
        ["render", "sheet", "--manifest", str(tmp_path / "none.json"), "--out", str(locked / "sheet.png")],
        ["stylize", "--take", str(take), "--out", str(tmp_path / "o.json"), "--plot", str(locked / "p.png")],
        ["protocol", "init", str(locked / "study")],
    ]
    try:
        for argv in runs:
            cmd = [sys.executable, "-c", "import sys; from protocol.cli import main; sys.exit(main())", *argv]
            proc = subprocess.run(unprivileged(cmd), capture_output=True, text=True, timeout=120)
            assert proc.returncode == 2, (argv, proc.stderr)
            assert proc.stderr.count("\n") == 1 and "toonface: error:" in proc.stderr, (argv, proc.stderr)
            assert str(locked) in proc.stderr, (argv, proc.stderr)  # the folder is named, before any input
            assert not list(locked.iterdir()) and not (tmp_path / "o.json").exists(), argv
    finally:
        locked.chmod(0o755)
