"""Opening input files for the readers: every failure is one ToonfaceError naming the file.

A missing file is ``file not found`` (``tests/test_formats_canonical.py``,
``test_nan_truncated_and_foreign_json``; ``tests/test_curves_cli.py``); bytes
that are not text are an error, never a ``UnicodeDecodeError`` (the fuzzing
tests of every ``tests/test_formats_*.py``).
"""

from __future__ import annotations

from pathlib import Path

from common.errors import ToonfaceError


def read_input_bytes(path: Path) -> bytes:
    """The file's bytes; a missing file, a folder or an unreadable file is a ToonfaceError."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ToonfaceError("file not found", path=path) from None
    except IsADirectoryError:
        raise ToonfaceError("is a folder, not a file", path=path) from None
    except OSError as exc:
        raise ToonfaceError(f"cannot read: {exc.strerror or exc}", path=path) from None


def read_input_text(path: Path, encoding: str = "utf-8") -> str:
    """The file decoded as ``encoding``; bytes that are not such text are a ToonfaceError."""
    raw = read_input_bytes(path)
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        raise ToonfaceError(f"not UTF-8 text (byte {exc.start})", path=path) from None
