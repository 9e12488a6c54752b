"""The participant dialog of `toonface study run` (PsychoPy's Qt dialog), typed into with QTest."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.display
REPO = Path(__file__).resolve().parents[1]

SCRIPT = """
import argparse
from PyQt6 import QtCore, QtWidgets
from PyQt6.QtTest import QTest
app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])

def fill():
    dialogs = [w for w in app.topLevelWidgets() if isinstance(w, QtWidgets.QDialog) and w.isVisible()]
    if not dialogs:
        QtCore.QTimer.singleShot(200, fill)
        return
    edits = dialogs[0].findChildren(QtWidgets.QLineEdit)
    QTest.keyClicks(edits[0], "P42")
    QTest.keyClicks(edits[-1], "31")
    box = dialogs[0].findChildren(QtWidgets.QDialogButtonBox)[0]
    box.button(QtWidgets.QDialogButtonBox.StandardButton.Ok).click()

QtCore.QTimer.singleShot(300, fill)
from study.launch import ask_participant
ns = argparse.Namespace(participant=None, age=None, sex=None)
ask_participant(ns)
print(ns.participant, ns.sex, ns.age)
"""


def test_dialog_asks_for_the_participant():
    if not os.environ.get("DISPLAY"):
        pytest.skip("no display (run under xvfb-run)")
    probe = subprocess.run(
        [sys.executable, "-c", "from PyQt6 import QtWidgets; QtWidgets.QApplication([])"], capture_output=True
    )
    if probe.returncode != 0:
        pytest.skip(
            "Qt cannot open a window here (Debian: libxcb-cursor0, libxcb-icccm4, libxkbcommon-x11-0)"
        )
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT], cwd=REPO, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split()[-3:] == ["P42", "female", "31"]
