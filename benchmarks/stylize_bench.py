"""Benchmark of the stylization core (not a test): ``python benchmarks/stylize_bench.py``.

Prints, for each method, on the real Live Link take (61 channels, 5.5 s at
60 fps) against the embedded one-minute example database: wall and CPU
seconds, keys in/out, reduction and RMS; the cost against databases of 1,
10 and 60 minutes (the database repeated) on a fixed set of channels; and
the fast distance, SAX and Viterbi matchers against their naive references
(tests/naive/) on the same input, as a ratio measured in the same run.

Options: ``--channels N`` channels for the database-size series (default 8),
``--sizes 1 10 60``, ``--skip-naive``, ``--methods distance sax hmm``,
``--repeat N`` runs per method on the real take (default 3; best and median
are printed, since other work on the machine makes single runs noisy).

The matchers' compiled kernels (numba) are loaded from their cache on a
process's first call; the in-process tables time warm runs, and the
"fresh process" table times each method's first call in a new Python
process (imports and the kernels' load included), as one ``toonface
stylize`` command pays it.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from curves.formats import read_take  # noqa: E402
from curves.model import Database  # noqa: E402
from stylize.matchers import distance, hmm, sax  # noqa: E402
from stylize.motion import motion_curve  # noqa: E402
from stylize.pipeline import stylize  # noqa: E402
from stylize.queries import make_queries  # noqa: E402
from stylize.segmentation import segment_dictionary  # noqa: E402
from stylize.synthetic import load_database  # noqa: E402
from tests.naive import sax as naive_sax  # noqa: E402
from tests.naive import sse as naive_sse  # noqa: E402
from tests.naive import viterbi as naive_viterbi  # noqa: E402

TAKE = REPO.parent / "shared/data/external/livelinkface-jmtechart/MySlate_3_Jason_Millers_iPhone.csv"


def timed(fn, *a, **kw):
    w, c = time.perf_counter(), time.process_time()
    out = fn(*a, **kw)
    return out, time.perf_counter() - w, time.process_time() - c


def real_take_table(take, db, methods, repeat):
    print(
        f"\n## Real take ({len(take.curves)} channels, {take.duration:.2f} s at {take.fps:g} fps) "
        f"against the embedded 1-minute database (best and median of {repeat} runs)\n"
    )
    print(
        "Each run gets a newly loaded database, so nothing derived from the database is reused; "
        "the last column reruns on one database object, which a caller stylizing many takes "
        "against one database gets.\n"
    )
    print(
        "| method | CPU s best | CPU s median | wall s best | wall s median | keys in | keys out | "
        "reduction | RMS | max dev | matches | CPU s best, database reused |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for m in methods:
        walls, cpus, warm = [], [], []
        for _ in range(repeat):
            fresh = load_database()
            (_, rep), wall, cpu = timed(stylize, take, fresh, m)
            walls.append(wall)
            cpus.append(cpu)
        stylize(take, db, m)  # the database's first use
        for _ in range(repeat):
            warm.append(timed(stylize, take, db, m)[2])
        t = rep.total
        print(
            f"| {m} | {min(cpus):.2f} | {np.median(cpus):.2f} | {min(walls):.2f} | {np.median(walls):.2f} | "
            f"{t.keys_in} | {t.keys_out} | {t.reduction:.1%} | {t.rms:.4f} | {t.max_dev:.3f} | {t.matches} | "
            f"{min(warm):.2f} |"
        )


FRESH = """
import sys, time
c0 = time.process_time()
sys.path.insert(0, {repo!r})
from stylize.synthetic import load_database
from curves.formats import read_take
from stylize.pipeline import stylize
take, db = read_take({take!r}), load_database()
c1 = time.process_time()
stylize(take, db, {method!r})
c2 = time.process_time()
stylize(take, db, {method!r})
c3 = time.process_time()
print(c1 - c0, c2 - c1, c3 - c2)
"""


def fresh_table(methods):
    print("\n## Fresh process: a method's first call in a new Python process (CPU s)\n")
    print("| method | imports + reading take and database | first stylize | second stylize |")
    print("|---|---|---|---|")
    for m in methods:
        code = FRESH.format(repo=str(REPO), take=str(TAKE), method=m)
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        a, b, c = (float(x) for x in out.stdout.split())
        print(f"| {m} | {a:.2f} | {b:.2f} | {c:.2f} |")


def size_table(take, db, methods, sizes, n_channels):
    names = [n for n in take.channels if np.ptp(take[n].values) > 0.2][:n_channels]
    sub = take.subset(names)
    print(f"\n## Database size (the 1-minute database repeated), {len(names)} channels: {', '.join(names)}\n")
    print("| method | " + " | ".join(f"{s} min CPU s" for s in sizes) + " | CPU per minute of database |")
    print("|---|" + "---|" * (len(sizes) + 1))
    for m in methods:
        cpus = []
        for s in sizes:
            big = Database(db.takes * s)
            _, _, cpu = timed(stylize, sub, big, m)
            cpus.append(cpu)
        per = " / ".join(f"{c / s:.3f}" for c, s in zip(cpus, sizes, strict=True))
        print(f"| {m} | " + " | ".join(f"{c:.2f}" for c in cpus) + f" | {per} |")


def naive_table(take, db):
    print("\n## Fast matcher vs naive reference, same input (channel jawOpen, 24 example segments)\n")
    print("| matcher | fast CPU s | naive CPU s | ratio | same result |")
    print("|---|---|---|---|---|")
    motion = motion_curve(take["jawOpen"], take.fps)
    segs = segment_dictionary(db, "jawOpen", motion_fps=take.fps)
    segs = [s for s in segs if s.span_frames(take.fps) < 120][:24]
    queries = make_queries(segs, take.fps, motion.n, (1.0,))
    p = motion.p
    # one warm-up call each, so that no compiled kernel's first load is timed
    distance.profiles(motion, queries)
    sax.profiles(motion, queries[:2], alphabet=5, paa=4, threshold=0.6)

    prof, _, fast = timed(distance.profiles, motion, queries)
    ref, _, slow = timed(lambda: [naive_sse.sse_scan(p, q.q) for q in queries])
    same = all(int(np.argmin(a.dist)) == int(np.argmin(b)) for a, b in zip(prof, ref, strict=True))
    name = "distance (SSE profile by window products)"
    print(f"| {name} | {fast:.4f} | {slow:.3f} | {slow / fast:.0f}x | {same} |")

    thr, w, a = 0.6, 4, 5
    flat = sax.FLAT * motion.range
    prof, _, fast = timed(sax.profiles, motion, queries, alphabet=a, paa=w, threshold=thr)
    ref, _, slow = timed(lambda: [naive_sax.profile(p, q.q, w, a, flat, thr) for q in queries])
    same = all(np.allclose(x.dist, y[0], rtol=1e-9) for x, y in zip(prof, ref, strict=True))
    print(f"| SAX (MINDIST-pruned) | {fast:.4f} | {slow:.3f} | {slow / fast:.0f}x | {same} |")

    few = queries[-3:]
    h = 6.0
    phi_p = hmm.features(motion.smooth, motion.slope, motion.curvature, h)
    chains = []
    for q in few:
        idx = hmm.node_indices(q.span, 2)
        d1 = np.gradient(q.q)
        chains.append((hmm.features(q.q, d1, np.gradient(d1), h)[idx], q.q[idx]))
    lam = np.ones(len(few))
    hmm.viterbi_batch(phi_p, motion.smooth, [c[0] for c in chains], [c[1] for c in chains], lam, 4)
    (cost, _, _), _, fast = timed(
        hmm.viterbi_batch,
        phi_p,
        motion.smooth,
        [c[0] for c in chains],
        [c[1] for c in chains],
        lam,
        motion.n - 1,
    )
    ref, _, slow = timed(
        lambda: [naive_viterbi.viterbi(phi_p, motion.smooth, c[0], c[1], 1.0)[0] for c in chains]
    )
    same = all(np.allclose(x, y, rtol=1e-12) for x, y in zip(cost, ref, strict=True))
    print(f"| Viterbi, full band (exact), 3 chains | {fast:.4f} | {slow:.3f} | {slow / fast:.0f}x | {same} |")
    _, _, fast4 = timed(
        hmm.viterbi_batch, phi_p, motion.smooth, [c[0] for c in chains], [c[1] for c in chains], lam, 4
    )
    print(
        f"| Viterbi, band 4 (the default), 3 chains | {fast4:.4f} | {slow:.3f} | {slow / fast4:.0f}x | "
        "(banded) |"
    )


def comparison_table(take, db, library_sets, min_range=0.02):
    """Each matcher beside bridge, Decimate and the Cartoon filter at its key count (stylize.compare)."""
    from stylize.compare import compare_take
    from stylize.style import style_features

    for lib_name, lib_takes in library_sets:
        lib = style_features(lib_takes)
        t0 = time.perf_counter()
        rows = compare_take(take, db, lib, {"distance": {}, "sax": {}, "hmm": {}}, name=TAKE.name)
        print(
            f"\n## At equal keys against {lib_name} ({sum(t.key_count for t in lib_takes)} keys; "
            f"{time.perf_counter() - t0:.0f} s for the table)\n"
        )
        print("| keys of | method | keys | RMS | max dev | style | coverage | L/R beyond mocap | s |")
        print("|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            cov = "-" if r["coverage"] is None else f"{r['coverage']:.0%}"
            cells = [r["group"], r["method"], r["keys"], f"{r['rms']:.4f}", f"{r['max_dev']:.3f}",
                     f"{r['style_distance']:.3f}", cov, f"{r['lr_asymmetry']:.3f}",
                     f"{r['seconds']:.2f}"]  # fmt: skip
            print("| " + " | ".join(map(str, cells)) + " |")
        print("\nGoal (issue 12), per matcher: style below bridge's, Decimate's and the Cartoon filter's; "
              "RMS within 3x Decimate's; L/R asymmetry beyond the mocap's at most 0.02:\n")  # fmt: skip
        for g in ("distance", "sax", "hmm"):
            sel = {r["method"]: r["style_distance"] for r in rows if r["group"] == g}
            me = next(r for r in rows if r["group"] == g and r["method"] == g)
            dec = next(r for r in rows if r["group"] == g and r["method"] == "decimate")
            beats = all(sel[g] < sel[b] for b in ("bridge", "decimate", "cartoon"))
            ratio = me["rms"] / dec["rms"]
            others = ", ".join(f"{b} {sel[b]:.3f}" for b in ("bridge", "decimate", "cartoon"))
            print(f"- {g}: style {sel[g]:.3f} vs {others} -> {'met' if beats else 'not met'}; "
                  f"RMS {ratio:.1f}x Decimate's -> {'met' if ratio <= 3 else 'not met'}; "
                  f"L/R {me['lr_asymmetry']:.3f} -> "
                  f"{'met' if me['lr_asymmetry'] <= 0.02 else 'not met'}")  # fmt: skip
    for m in ("distance", "sax", "hmm"):
        out, rep = stylize(take, db, m)
        moving = [n for n in take.curves if np.ptp(take[n].values) > min_range]
        misses = sorted(((rep.channels[n].max_dev, n) for n in moving), reverse=True)
        quiet = [n for n in take.curves if np.ptp(take[n].values) <= min_range]
        noisy = [(n, len(out[n])) for n in quiet if len(out[n]) > 2]
        print(f"- {m}: largest local miss {misses[0][0]:.3f} ({misses[0][1]}), "
              f"{sum(d > 0.1 for d, _ in misses)} of {len(moving)} moving channels miss by more than 0.1; "
              f"{len(noisy)} of {len(quiet)} quiet channels get more than 2 keys "
              f"({', '.join(f'{n} {k}' for n, k in noisy[:4])})")  # fmt: skip


def baseline_times(take, db, repeat):
    """Decimate and the Cartoon filter timed against the matchers in the same run, as ratios."""
    print(f"\n## Baselines against the matchers, wall seconds (best of {repeat}; one Blender child each)\n")
    best = {}
    for m in ("distance", "sax", "hmm", "bridge"):
        best[m] = min(timed(stylize, take, db, m)[1] for _ in range(repeat))
    counts = {n: f.keys_out for n, f in stylize(take, db, "distance")[1].channels.items()}
    for m in ("decimate", "cartoon"):
        best[m] = min(timed(stylize, take, db, m, keys=counts)[1] for _ in range(repeat))
    print("| method | wall s | / distance |")
    print("|---|---|---|")
    for m, sec in best.items():
        print(f"| {m} | {sec:.2f} | {sec / best['distance']:.2f}x |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--methods", nargs="+", default=["distance", "sax", "hmm"])
    ap.add_argument("--sizes", nargs="+", type=int, default=[1, 10, 60])
    ap.add_argument("--channels", type=int, default=8)
    ap.add_argument("--skip-naive", action="store_true")
    ap.add_argument("--repeat", type=int, default=3, help="runs per method on the real take")
    ap.add_argument("--skip-comparison", action="store_true", help="no baselines table")
    args = ap.parse_args()
    take = read_take(TAKE)
    db = load_database()
    import os

    print(f"# stylize benchmark ({os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at start)")
    fresh_table(args.methods)
    real_take_table(take, db, args.methods, args.repeat)
    if not args.skip_naive:
        naive_table(take, db)
    size_table(take, db, args.methods, args.sizes, args.channels)
    if not args.skip_comparison:
        faces = sorted((REPO.parent / "shared/data/external/noto-emoji-lottie-faces").glob("*.json"))
        faces += sorted((REPO.parent / "shared/data/external/noto-emoji-lottie").glob("*.json"))
        sets = [("the embedded example database", db.takes)]
        if faces:
            sets.append((f"the {len(faces)} hand-keyed Noto faces", [read_take(f) for f in faces]))
        comparison_table(take, db, sets)
        baseline_times(take, db, args.repeat)


if __name__ == "__main__":
    main()
