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
