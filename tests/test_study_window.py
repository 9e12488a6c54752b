"""Fullscreen or a window: the command line wins over the protocol's ``[study] fullscreen``; no cursor."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import pytest

from common.errors import ToonfaceError
from data_schema.study import StudyConfig, StudyProtocol
from study.launch import window_mode
from study.session_setup import StudyInputs


def inputs(fullscreen: bool) -> StudyInputs:
    protocol = StudyProtocol(study=StudyConfig(fullscreen=fullscreen))
    return StudyInputs(Path("protocol.toml"), protocol, Path("clips.json"), {}, "unrefined")


def args(**given) -> argparse.Namespace:
    base = dict(fullscreen=False, windowed=False, window_size=None, simulate=False)
    return argparse.Namespace(**{**base, **given})


@pytest.mark.parametrize("configured", [True, False])
def test_the_command_line_wins_over_the_protocol(configured):
    fullscreen, why = window_mode(args(), inputs(configured))
    assert fullscreen is configured and f"[study] fullscreen = {str(configured).lower()}" in why
    assert window_mode(args(windowed=True), inputs(configured)) == (False, "--windowed")
    assert window_mode(args(window_size=(800, 600)), inputs(configured)) == (False, "--window-size")
    assert window_mode(args(fullscreen=True), inputs(configured)) == (True, "--fullscreen")
    assert window_mode(args(simulate=True), inputs(configured))[0] is False
    with pytest.raises(ToonfaceError, match="leave out --fullscreen"):
        window_mode(args(fullscreen=True, window_size=(800, 600)), inputs(configured))


def test_fullscreen_and_windowed_cannot_both_be_given():
    from study.cli import build_parser

    base = ["run", "--protocol", "p.toml", "--clips", "m.json"]
    with pytest.raises(ToonfaceError, match="not allowed with argument"):
        build_parser().parse_args([*base, "--fullscreen", "--windowed"])


@pytest.mark.display
def test_the_window_hides_the_mouse_cursor():
    if not os.environ.get("DISPLAY"):
        pytest.skip("no display (run under xvfb-run)")
    from study.experiment import open_window

    win = open_window(StudyConfig(), fullscreen=False, size=(160, 120), realtime=False)
    try:
        assert win.mouseVisible is False
        assert win.winHandle._mouse_visible is False  # what pyglet told the X server
    finally:
        win.close()
