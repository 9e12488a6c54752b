"""Byte fuzzing shared by the binary and text format readers' tests.

A reader may reject a damaged file only with ToonfaceError; any other
exception escaping ``read_take`` fails the test.
"""

from __future__ import annotations

from pathlib import Path

from hypothesis import strategies as st

from common.errors import ToonfaceError
from curves.formats import read_take

CUT = st.integers(min_value=0, max_value=20000)
JUNK = st.binary(max_size=12)
AT = st.integers(0, 20000)


def read_damaged(source: bytes, suffix: str, folder: Path, cut: int, junk: bytes, at: int) -> None:
    """Overwrite ``source`` with ``junk`` at ``at``, truncate it (odd ``cut``) and read it."""
    data = source[:at] + junk + source[at + len(junk) :]
    p = folder / f"f{suffix}"
    p.write_bytes(data[: max(cut, len(data) // 3)] if cut % 2 else data)
    try:
        read_take(p)
    except ToonfaceError:
        pass
