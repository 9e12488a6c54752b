"""The project's one error type.

Every error a user can cause (a malformed file, a NaN in a curve, an unknown
channel, a parameter out of range) is raised as :class:`ToonfaceError` with a
message that names the file, the row/channel/key and what is wrong.  The CLI
prints that message as one line and exits with status 2.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path


class ToonfaceError(Exception):
    """A problem with the user's input or parameters (CLI exit status 2)."""

    def __init__(self, message: str, *, path: str | Path | None = None) -> None:
        self.path = None if path is None else str(path)
        super().__init__(f"{self.path}: {message}" if self.path else message)


def run_cli(main: Callable[[list[str] | None], int | None], argv: list[str] | None = None) -> int:
    """Run a CLI ``main``; a ToonfaceError becomes one line on stderr and status 2."""
    try:
        return int(main(argv) or 0)
    except ToonfaceError as exc:
        print(f"toonface: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("toonface: interrupted", file=sys.stderr)
        return 130
