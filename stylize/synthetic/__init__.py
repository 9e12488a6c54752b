"""Synthetic stand-ins, for tests and for the default protocol's mocap stand-ins: not an artist's keys.

The default database is real (:mod:`stylize.database`: the Noto faces).  This
seeded generator stays for what needs material whose every property is known:
the tests, and the default protocol's "mocap" takes other than the Live Link
one.  ``load_database()`` returns the two synthetic takes shipped beside this module
(``anger.json`` and ``happiness.json``: 30 s each at 30 fps, one minute in
all, like the paper's commissioned database), on the ARKit channel names of
a Live Link Face take.  They are made by the seeded generator
:mod:`stylize.synthetic.generator` (``python -m stylize.synthetic`` rewrites
them); its :func:`keyed_take` and :func:`performance_take` make held-out
material with other seeds.  See README.md here: these are *not* an
artist's keys.
"""

from __future__ import annotations

from pathlib import Path

from curves.model import Database, Take
from stylize.synthetic.generator import CHANNELS, EMOTIONS, keyed_take, performance_take

__all__ = [
    "CHANNELS",
    "DATABASE_FILES",
    "EMOTIONS",
    "build_database",
    "keyed_take",
    "load_database",
    "performance_take",
]

HERE = Path(__file__).resolve().parent
SEED = 2017
SECONDS = 30.0
DATABASE_FILES: dict[str, Path] = {e: HERE / f"{e}.json" for e in EMOTIONS}
NAME = "<synthetic example database>"


def build_database() -> list[Take]:
    """Generate the embedded database's takes (what the shipped files hold)."""
    return [keyed_take(e, SEED, SECONDS, fps=30) for e in EMOTIONS]


def load_database() -> Database:
    """The synthetic example database (anger and happiness, 30 s each, ARKit channels): for tests."""
    from curves.formats import read_take

    return Database([read_take(DATABASE_FILES[e]) for e in EMOTIONS])


def write_database() -> list[Path]:
    """Regenerate the shipped files from the generator."""
    from curves.formats import write_take

    out = []
    for tk in build_database():
        path = DATABASE_FILES[tk.meta["emotion"]]
        write_take(tk, path)
        out.append(path)
    return out
