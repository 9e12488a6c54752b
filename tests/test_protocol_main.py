"""`toonface protocol run`: -j defaults to the usable cores, and the run's first line says the number."""

from __future__ import annotations

import pytest

from common.cli import default_jobs
from common.errors import run_cli


@pytest.mark.parametrize(("argv", "jobs", "how"), [([], default_jobs(), "the cores this process may use"),
                                                   (["-j", "3"], 3, "given")])  # fmt: skip
def test_the_first_line_names_the_jobs(argv, jobs, how, tmp_path, capsys, monkeypatch) -> None:
    import protocol.main as M

    seen = {}

    def no_stages(ctx, stages, from_stage=None):  # the stages themselves are tests/test_protocol_e2e.py's
        seen["jobs"] = ctx.jobs
        return {}

    monkeypatch.setattr(M, "run_stages", no_stages)
    assert run_cli(M.main, ["run", "--quick", "--out", str(tmp_path / "run"), "--no-progress", *argv]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(f"protocol: ruhland2017-default --quick: -j {jobs} ({how}), executor local")
    assert seen["jobs"] == jobs


def test_zero_jobs_is_one_line_and_exit_2(tmp_path, capsys) -> None:
    import protocol.main as M

    assert run_cli(M.main, ["run", "--quick", "--out", str(tmp_path / "run"), "-j", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["toonface: error: -j 0: the number of jobs must be at least 1"]
    assert not (tmp_path / "run").exists()
