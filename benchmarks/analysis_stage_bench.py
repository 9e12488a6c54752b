"""Time the protocol's analysis stage on a finished run, and compare two stages' outputs.

    .venv/bin/python benchmarks/analysis_stage_bench.py run OUT --work DIR [-j N]
    .venv/bin/python benchmarks/analysis_stage_bench.py compare DIR_A DIR_B

``run`` reads ``OUT/study/responses`` and ``OUT/stylize/reports`` of a
finished ``toonface protocol run`` (``--quick`` or not), runs the analysis
stage (``protocol.analysis_stage.run_analysis``, the code ``protocol run``
calls) into the new folder ``DIR`` and prints how long the imports and the
stage took inside the process, and the cpu seconds of the process and of
the child that draws the charts (``-j 2``); time the whole process from outside
(``/usr/bin/time -v``) for the start-up too.  ``-j N`` is ``protocol
run``'s (1: everything in one process; more: a forked child draws the bar
charts while the tables are computed).

``compare`` checks that two analysis folders hold the same results: every
table file (JSON, CSV, LaTeX, markdown) and every PNG byte for byte, every
SVG byte for byte once its date and the ids matplotlib draws at random
(``svg.hashsalt``) are numbered in order of appearance.  It prints one line
per difference and exits 1 if there is any.
"""

from __future__ import annotations

import argparse
import re
import resource
import sys
import time
from pathlib import Path

SVG_DATE = re.compile(rb"<dc:date>[^<]*</dc:date>")
SVG_ID = re.compile(rb'(?<=id=")[^"]+|(?<=href="#)[^"]+|(?<=url\(#)[^)]+')


def normalized_svg(data: bytes) -> bytes:
    """An SVG without its date, its ids renamed ``id0, id1, ...`` in order of first appearance."""
    names: dict[bytes, bytes] = {}

    def rename(m: re.Match[bytes]) -> bytes:
        return names.setdefault(m.group(0), b"id%d" % len(names))

    return SVG_ID.sub(rename, SVG_DATE.sub(b"<dc:date/>", data))


def compare(a: Path, b: Path) -> list[str]:
    """Differences between two analysis folders (files missing on either side, content)."""
    skip = {"stage.json", ".inputs.sha256"}
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file() and p.name not in skip}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file() and p.name not in skip}
    out = [f"only in {a}: {p}" for p in sorted(files_a - files_b)]
    out += [f"only in {b}: {p}" for p in sorted(files_b - files_a)]
    for rel in sorted(files_a & files_b):
        da, db = (a / rel).read_bytes(), (b / rel).read_bytes()
        if rel.suffix == ".svg":
            da, db = normalized_svg(da), normalized_svg(db)
        if da != db:
            out.append(f"differs: {rel}")
    return out


def run(out: Path, work: Path, jobs: int) -> None:
    t0 = time.perf_counter()
    from protocol.analysis_stage import run_analysis
    from protocol.config import load_config
    from protocol.runner import RunContext

    config, config_path, base = load_config(None)
    ctx = RunContext(config=config, config_path=config_path, base=base, out=out, jobs=jobs)
    t1 = time.perf_counter()
    work.mkdir(parents=True)
    run_analysis(ctx, work)
    t2 = time.perf_counter()
    own = resource.getrusage(resource.RUSAGE_SELF)
    child = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(
        f"-j {jobs}: imports before the stage {t1 - t0:.2f} s, analysis stage {t2 - t1:.2f} s; "
        f"cpu of this process {own.ru_utime + own.ru_stime:.2f} s, "
        f"of the chart child {child.ru_utime + child.ru_stime:.2f} s"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the analysis stage on OUT's responses and reports")
    r.add_argument("out", type=Path, help="out folder of a finished protocol run")
    r.add_argument("--work", type=Path, required=True, help="new folder for the stage's files")
    r.add_argument("-j", "--jobs", type=int, default=1, help="as protocol run -j")
    c = sub.add_parser("compare", help="compare two analysis folders")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = ap.parse_args()
    if args.cmd == "run":
        run(args.out, args.work, args.jobs)
        return 0
    diffs = compare(args.a, args.b)
    for d in diffs:
        print(d)
    n = sum(1 for _ in args.a.rglob("*") if _.is_file())
    print(f"{len(diffs)} difference(s) among {n} files", file=sys.stderr)
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
