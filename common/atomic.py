"""Write output files so that a failure never leaves a half-written file.

Data go to a temporary file in the destination folder, are flushed and
fsync'ed, and the temporary file is renamed over the destination only when
writing succeeded (``os.replace`` is atomic on POSIX).

Output *folders* are guarded by :func:`output_folder`: checked before any
work starts, created, and removed again if the work fails, so a failed
command leaves no empty or half-filled folder behind.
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


def _nearest_existing(path: Path) -> Path:
    """``path`` itself or its closest ancestor that exists (``Path('.')`` at the end of a relative path)."""
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    return probe


def check_output_folder(path: str | Path) -> Path:
    """Check that ``path`` is, or can be created as, a folder this process may write; create nothing.

    The check is a real write (a temporary file made and removed in the folder,
    or in its nearest existing ancestor when the folder does not exist yet), so
    it also holds for root on a read-only file system or under dropped
    capabilities, where ``os.access`` answers wrongly.

    Raises
    ------
    ToonfaceError
        One line naming the folder: it is a file, an ancestor is a file, or it
        cannot be written or created (permission, read-only file system, ...).
        Tested in ``tests/test_study_output.py``.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ToonfaceError("output folder exists and is not a folder", path=path)
    existing = _nearest_existing(Path(os.path.abspath(path)))
    if not existing.is_dir():
        raise ToonfaceError(f"cannot create the output folder: {existing} is a file, not a folder", path=path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=".toonface-write-check.", dir=existing)
    except OSError as exc:
        what = "is not writable" if path.exists() else f"cannot be created ({existing} is not writable)"
        raise ToonfaceError(f"output folder {what}: {exc.strerror or exc}", path=path) from None
    os.close(fd)
    os.unlink(tmp)
    return path


class OutputFolder(os.PathLike):
    """The folder :func:`output_folder` guards: a path, and :meth:`keep` to keep it whatever happens."""

    def __init__(self, path: Path, created: Path | None) -> None:
        self.path = path
        self.created = created  # the topmost folder this guard created (None: it existed)
        self.kept = False

    def __fspath__(self) -> str:
        return str(self.path)

    def keep(self) -> None:
        """From now on the folder stays even if the block fails (it holds data that must not be lost)."""
        self.kept = True


@contextlib.contextmanager
def output_folder(path: str | Path) -> Iterator[OutputFolder]:
    """Guard an output folder: check it before any work, create it, remove it again if the block fails.

    On entry :func:`check_output_folder` runs (nothing is created when it
    fails), then the folder and any missing parents are created.  If the
    block raises, every folder this guard created is removed with what the
    block wrote into it -- unless the block called ``keep()`` on the yielded
    :class:`OutputFolder` (the study does once a participant's answer is in
    it).  A folder that already existed is never removed.  For an output
    *file*, guard its folder: ``with output_folder(out.parent): ...``.
    An ``OSError`` while creating the folder becomes a one-line ToonfaceError.

    Tested in ``tests/test_study_output.py``.
    """
    path = Path(path)
    check_output_folder(path)
    absolute = Path(os.path.abspath(path))
    existing = _nearest_existing(absolute)
    created = None
    if existing != absolute:
        created = existing / absolute.relative_to(existing).parts[0]
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ToonfaceError(
                f"cannot create the output folder: {exc.strerror or exc}", path=path
            ) from None
    guard = OutputFolder(path, created)
    try:
        yield guard
    except BaseException:
        if created is not None and not guard.kept:
            import shutil

            shutil.rmtree(created, ignore_errors=True)
        raise
