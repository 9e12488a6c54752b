"""Hand a take to an animator as a .blend, and read the polished .blend back (parent side).

:func:`export_blend` writes the take onto a rig as a layered action and
saves the scene (fps, frame range, camera set), so the animator opens it and
polishes in the Graph Editor; :func:`read_blend` reads the action back into a
:class:`~curves.model.Take` (keys the animator left alone come back
exactly, edited keys at Blender's float32 precision), ready to be a
"refined" condition.  Both run Blender in a child process.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from common.errors import ToonfaceError
from curves.model import Take
from render.child import run_child


def _take_file(take: Take | str | Path, tmp: Path) -> str:
    if isinstance(take, Take):
        from curves.formats import write_take

        path = tmp / "take.json"
        write_take(take, path)
        return str(path)
    p = Path(take)
    if not p.is_file():
        raise ToonfaceError("take file does not exist", path=p)
    return str(p.resolve())


def export_blend(take: Take | str | Path, rig: str | Path, out: str | Path,
                 channel_map: dict[str, str] | None = None) -> dict:  # fmt: skip
    """Save ``take`` on ``rig`` ("toonface-head" or a .blend/.glb) as ``out`` (.blend).

    Returns the child's result (``missing_channels``: take channels the rig lacks).
    """
    out = Path(out).resolve()
    if out.suffix.lower() != ".blend":
        raise ToonfaceError("output must end in .blend", path=out)
    if not out.parent.is_dir():
        raise ToonfaceError("output folder does not exist", path=out.parent)
    rig_spec = str(rig) if str(rig) == "toonface-head" else str(Path(rig).resolve())
    with tempfile.TemporaryDirectory(prefix="toonface-export-") as tmp:
        job = {"mode": "export-blend", "take": _take_file(take, Path(tmp)), "rig": rig_spec,
               "out": str(out), "channel_map": channel_map or {}, "clip_id": out.stem}  # fmt: skip
        (result,) = run_child(job)
    if not result.get("ok"):
        raise ToonfaceError(str(result.get("error")))
    return result


def read_blend(path: str | Path, action: str | None = None) -> Take:
    """The take in ``path``'s action (toonface's, else the first with face channels)."""
    from curves.formats import read_take

    path = Path(path).resolve()
    if not path.is_file():
        raise ToonfaceError(".blend file does not exist", path=path)
    with tempfile.TemporaryDirectory(prefix="toonface-import-") as tmp:
        out = Path(tmp) / "take.json"
        (result,) = run_child({"mode": "import-blend", "blend": str(path), "out": str(out), "action": action})
        if not result.get("ok"):
            raise ToonfaceError(str(result.get("error")))
        return read_take(out)
