"""Time `toonface protocol run` as a user types it: each stage's seconds and share, and the re-run.

    .venv/bin/python benchmarks/protocol_bench.py --quick --runs 2 [--json bench.json] [-- EXTRA ARGS]
    .venv/bin/python benchmarks/protocol_bench.py --runs 1          # the default protocol

Each run is a fresh output folder and the command exactly as the README gives
it (``-j`` left to its default unless given after ``--``), then the same
command again with nothing changed (every stage skipped).  It prints, per
run, the wall seconds of the whole command and of each stage (from the
run's own ``protocol: STAGE: done in S s`` lines), each stage's share of
the stages' sum, the re-run against the first run, and the load average
before and after: the shares and the re-run ratio are the figures that
travel between machines; the seconds hold for this machine only.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
STAGES = ("stylize", "render", "study", "analysis", "report")
DONE = re.compile(r"^protocol: (\w+): done in ([0-9.]+) s$")


def machine() -> str:
    """A line about this machine: CPU model, usable cores, load."""
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.node()}: {model}, {len(os.sched_getaffinity(0))} usable cores"


def one_run(args: list[str], out: Path) -> dict:
    """One fresh run and its unchanged re-run, timed from outside; the stages' seconds from stderr."""
    cmd = [sys.executable, "-m", "protocol", "run", "--out", str(out), "--no-progress", *args]
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"protocol run failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    stages = {m[1]: float(m[2]) for m in map(DONE.match, proc.stderr.splitlines()) if m}
    load1 = os.getloadavg()[0]
    t0 = time.perf_counter()
    again = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    rerun = time.perf_counter() - t0
    skipped = again.stderr.count("inputs unchanged, skipped")
    return {"wall": wall, "stages": stages, "rerun": rerun, "rerun_skipped": skipped,
            "first_line": proc.stderr.splitlines()[0], "load_before": load0, "load_after": load1}  # fmt: skip


def table(runs: list[dict]) -> str:
    """Median seconds and median share of every stage, the whole run, the re-run and its ratio."""
    lines = ["| | median s | range s | share of the stages (median) |", "|---|---|---|---|"]
    for s in STAGES:
        secs = [r["stages"].get(s, 0.0) for r in runs]
        shares = [r["stages"].get(s, 0.0) / sum(r["stages"].values()) for r in runs]
        lines.append(f"| {s} | {statistics.median(secs):.1f} | {min(secs):.1f}-{max(secs):.1f} | "
                     f"{statistics.median(shares):.2f} |")  # fmt: skip
    walls = [r["wall"] for r in runs]
    reruns = [r["rerun"] for r in runs]
    ratio = [r["rerun"] / r["wall"] for r in runs]
    lines.append(f"| whole run | {statistics.median(walls):.1f} | {min(walls):.1f}-{max(walls):.1f} | |")
    lines.append(f"| re-run, nothing changed | {statistics.median(reruns):.2f} | "
                 f"{min(reruns):.2f}-{max(reruns):.2f} | "
                 f"{statistics.median(ratio):.4f} of the run |")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="time `protocol run --quick`")
    p.add_argument("--runs", type=int, default=2)
    p.add_argument("--json", type=Path, help="write every run's figures here")
    p.add_argument("extra", nargs="*", help="more `protocol run` arguments (after --), e.g. -j 1")
    a = p.parse_args(argv)
    args = (["--quick"] if a.quick else []) + a.extra
    print(machine())
    print(f"command: toonface protocol run {' '.join(args)} (fresh --out each run)")
    runs = []
    for i in range(a.runs):
        tmp = Path(tempfile.mkdtemp(prefix="toonface-protocol-bench-"))
        try:
            r = one_run(args, tmp / "run")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        runs.append(r)
        print(f"run {i + 1}: {r['wall']:.1f} s, re-run {r['rerun']:.2f} s "
              f"({r['rerun_skipped']} stages skipped), "
              f"load {r['load_before']:.1f} -> {r['load_after']:.1f}; {r['first_line']}")  # fmt: skip
    print(table(runs))
    if a.json:
        a.json.write_text(json.dumps({"machine": machine(), "args": args, "runs": runs}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
