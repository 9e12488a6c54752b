"""Write output files so that a failure never leaves a half-written file.

Data go to a temporary file in the destination folder, are flushed and
fsync'ed, and the temporary file is renamed over the destination only when
writing succeeded (``os.replace`` is atomic on POSIX).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from common.errors import ToonfaceError


def _umask() -> int:
    try:  # Linux reports it without changing it (os.umask would, for every thread)
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _default_mode(path: str | Path) -> None:
    """Give the finished file the permissions a plain ``open()`` would (mkstemp makes it 0600)."""
    os.chmod(path, 0o666 & ~_umask())


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "w", encoding: str | None = "utf-8") -> Iterator[IO]:
    """Open a temporary sibling of ``path``; rename it onto ``path`` on success."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ToonfaceError("output folder does not exist", path=folder)
    if not os.access(folder, os.W_OK):
        raise ToonfaceError("output folder is not writable", path=folder)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, mode, encoding=None if "b" in mode else encoding) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        _default_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_path(path: str | Path) -> contextlib.AbstractContextManager[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` on success.

    For writers that insist on a file name (matplotlib, ffmpeg, Blender).
    The temporary name keeps the destination's suffix so format detection works.
    """

    @contextlib.contextmanager
    def _ctx() -> Iterator[Path]:
        dest = Path(path)
        folder = dest.parent if str(dest.parent) else Path(".")
        if not folder.is_dir():
            raise ToonfaceError("output folder does not exist", path=folder)
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.stem}.", suffix=f".tmp{dest.suffix}", dir=folder)
        os.close(fd)
        tmp_path = Path(tmp)
        try:
            yield tmp_path
            if tmp_path.exists():
                _default_mode(tmp_path)
            os.replace(tmp_path, dest)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                tmp_path.unlink()
            raise

    return _ctx()
