"""The one argument parser every ``toonface`` command is built on.

:class:`Parser` is argparse with the project's error contract: a usage error
(an unknown option, a missing argument, a bad choice) is a
:class:`~common.errors.ToonfaceError`, which :func:`common.errors.run_cli`
prints as one line on stderr with exit status 2, like every other user error.
``tests/test_cli_errors.py`` checks this for every command.
"""

from __future__ import annotations

import argparse
import os
from typing import NoReturn

from common.errors import ToonfaceError

__all__ = ["Parser", "default_jobs", "subcommands"]


class Parser(argparse.ArgumentParser):
    """argparse that raises :class:`ToonfaceError` ("PROG: MESSAGE (see --help)") instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise ToonfaceError(f"{self.prog}: {message} (see --help)")


def subcommands(parser: argparse.ArgumentParser, dest: str = "command") -> argparse._SubParsersAction:
    """Required sub-commands of ``parser`` whose parsers are :class:`Parser` too."""
    return parser.add_subparsers(dest=dest, required=True, parser_class=Parser)


def default_jobs() -> int:
    """The number of cores this process may use (``os.sched_getaffinity``): every ``-j``'s default."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)
