"""The protocol's takes from its config: a file, or the named generator.

:func:`load_take_source` reads a ``[[takes]]`` / ``[[database.takes]]``
entry (:class:`data_schema.protocol.TakeSource`) relative to the config's
folder and records its emotion, example and credit in the take's meta.
"""

from __future__ import annotations

from pathlib import Path

from common.errors import ToonfaceError
from curves.model import Take

__all__ = ["load_take_source"]


def load_take_source(source, base: Path, fps_hint: float = 60.0) -> Take:  # source: TakeSource
    """Read a take file, a face of the default library (looped), or call the named generator."""
    if source.face is not None:
        from curves.takes import loop
        from stylize.database import CREDIT, default_database

        faces = {Path(str(t.meta.get("source", ""))).stem: t for t in default_database().takes}
        if source.face not in faces:
            raise ToonfaceError(
                f"{source.emotion} example {source.example}: the default library has no face "
                f"{source.face!r} (it has {', '.join(sorted(faces)[:6])}, ...)"
            )
        take = loop(faces[source.face], source.seconds)
        take.meta["source"] = f"Noto face {source.face} (curves/mappings/noto-arkit-library.json)"
        take.meta.setdefault("credit", CREDIT)
    elif source.file is not None:
        from curves.formats import read_take

        path = Path(source.file)
        path = path if path.is_absolute() else base / path
        if not path.is_file():
            raise ToonfaceError(
                f"take file of {source.emotion} example {source.example} not found", path=path
            )
        take = read_take(path)
        take.meta.setdefault("source", str(path.name))
    else:
        from stylize import synthetic

        if source.generate == "performance":
            take = synthetic.performance_take(source.emotion, source.seed, source.seconds)
        else:
            take = synthetic.keyed_take(source.emotion, source.seed, source.seconds)
        take.meta.setdefault("source", f"stylize.synthetic.{source.generate}_take(seed={source.seed})")
    take.meta["emotion"] = source.emotion
    take.meta["example"] = source.example
    if source.credit:
        take.meta["credit"] = source.credit
    return take
