"""``toonface evaluate --mocap TAKE --library FILE... -- OUTPUT... [--json]``.

The outputs come after ``--`` when ``--library`` lists files before them (or
before the options: ``toonface evaluate OUTPUT... --mocap TAKE --library FILE...``).

Measures every output against the mocap take it came from and an artist
library (:mod:`stylize.evaluate`): a table on stdout, or the JSON of
:mod:`data_schema.evaluate` with ``--json`` (to a file with ``--out``).
Without ``--library`` the default library (the Noto faces, :mod:`stylize.database`) is the library.
``tests/test_evaluate.py`` runs it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from common.atomic import atomic_write
from common.cli import Parser
from common.errors import ToonfaceError
from curves.options import add_reader_options, read_with_options
from data_schema.evaluate import Evaluation

__all__ = ["main", "table"]


def build_parser() -> Parser:
    p = Parser(
        prog="toonface evaluate", description="measure stylized outputs against the mocap and a library"
    )
    p.add_argument("--mocap", required=True, help="the mocap take the outputs were made from")
    add_reader_options(p)
    p.add_argument("--library", nargs="+", metavar="FILE", help="library or take files (default: Noto faces)")
    p.add_argument("outputs", nargs="*", metavar="OUTPUT", help="stylized takes (any readable format)")
    p.add_argument("--json", action="store_true", help="print the JSON instead of the table")
    p.add_argument("--out", type=Path, help="write the JSON here instead of printing it")
    return p


def table(ev: Evaluation) -> str:
    """The measures as an aligned text table, one row per output."""

    def cell(x: float | None, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    head = ["output", "method", "keys", "fewer", "rms", "max dev", "coverage", "style", "L/R", "jitter"]
    rows = [
        [
            r.name,
            r.method or "-",
            str(r.keys),
            f"{r.reduction:.1%}",
            f"{r.rms:.4f}",
            f"{r.max_dev:.3f}",
            cell(r.coverage, ".1%"),
            f"{r.style_distance:.3f}",
            f"{r.lr_asymmetry:.3f}",
            f"{r.jitter:.2e}",
        ]
        for r in ev.results
    ]
    widths = [max(len(x) for x in col) for col in zip(head, *rows, strict=True)]
    lines = [
        f"mocap {ev.mocap.file}: {ev.mocap.keys} keys on {ev.mocap.channels} channels, "
        f"jitter {ev.mocap.jitter:.2e}",
        f"library: {ev.library.takes} takes, {ev.library.curves} curves, {ev.library.keys} keys",
        "  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)),
    ]
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from curves.formats import read_take
    from stylize.database import DEFAULT_NAME, default_database, read_database
    from stylize.evaluate import evaluate_outputs

    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if not args.outputs:
        parser.error("no OUTPUT to evaluate (after --library FILE..., put the outputs after --)")
    if args.out is not None and not (args.out.parent if str(args.out.parent) else Path(".")).is_dir():
        raise ToonfaceError("output folder does not exist", path=args.out.parent)
    mocap = read_with_options(args.mocap, args)
    if args.library:
        library = read_database(args.library).takes
        names = list(args.library)
    else:
        library = default_database().takes
        names = [DEFAULT_NAME]
    outputs = [(f, read_take(f)) for f in args.outputs]
    ev = evaluate_outputs(mocap, library, outputs, args.mocap, names)
    if args.out is not None:
        with atomic_write(args.out) as fh:
            fh.write(ev.to_json())
    elif args.json:
        print(ev.to_json(), end="")
    if (args.out is None and not args.json) or args.out is not None:
        print(table(ev))
    return 0
