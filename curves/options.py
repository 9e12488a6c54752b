"""The reader options every command that reads a curve file takes, in one place.

``toonface curves info|convert|plot`` and ``toonface stylize --take`` add them
with :func:`add_reader_options` and read with :func:`read_with_options`;
``toonface curves convert`` and ``toonface stylize --out`` add the writer
option ``--node`` with :func:`add_writer_options` and check it with
:func:`writer_options`.  ``tests/test_curves_cli.py`` checks that an option a
format cannot use is a one-line error naming the file.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from common.errors import ToonfaceError
from curves.model import Take

__all__ = ["add_reader_options", "add_writer_options", "read_with_options", "writer_options"]


def add_reader_options(p: argparse.ArgumentParser) -> None:
    """Add the reader options ``--animation``, ``--fps`` and ``--subframes`` to ``p``."""
    p.add_argument("--animation", help="glTF / Flare: animation name or index (default: the first)")
    p.add_argument(
        "--fps", type=float, help="Live Link CSV / glTF: frame rate of the keys (default: inferred)"
    )
    p.add_argument(
        "--subframes", action="store_true", help="Live Link CSV: place rows by their full timecode FF.fff"
    )


def read_with_options(path: str | Path, args: argparse.Namespace) -> Take:
    """Read ``path`` with the reader options in ``args``; an option the format cannot take is an error."""
    from curves.formats import read_take

    p = Path(path)
    ext = p.suffix.lower()
    kw: dict[str, Any] = {}
    if args.animation is not None:
        if ext not in (".gltf", ".glb", ".vrma", ".flr"):
            raise ToonfaceError("--animation applies to glTF and Flare files only", path=p)
        kw["animation"] = int(args.animation) if args.animation.isdigit() else args.animation
    if args.fps is not None:
        if ext not in (".csv", ".gltf", ".glb", ".vrma"):
            raise ToonfaceError("--fps applies to Live Link CSV and glTF files only", path=p)
        kw["fps"] = args.fps
    if args.subframes:
        if ext != ".csv":
            raise ToonfaceError("--subframes applies to Live Link CSV files only", path=p)
        kw["subframes"] = True
    return read_take(p, **kw)


def add_writer_options(p: argparse.ArgumentParser) -> None:
    """Add the writer option ``--node`` to ``p``."""
    p.add_argument("--node", help="Maya .anim: the node every curve is addressed to (default: the rig)")


def writer_options(out: str | Path, node: str | None) -> dict[str, Any]:
    """The keywords of ``write_take(take, out, ...)`` for ``--node``, checked before anything is read:
    ``--node`` on another format than Maya .anim, or a name Maya cannot take, is an error."""
    if node is None:
        return {}
    from curves.formats.maya_write import check_node

    if Path(out).suffix.lower() != ".anim":
        raise ToonfaceError("--node applies to Maya .anim output only", path=out)
    return {"node": check_node(node, out)}
