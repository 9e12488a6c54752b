"""Two artists' libraries (not a test): ``python benchmarks/two_artists.py [--skip-blender] [--plot PNG]``.

Shows that the mapping and the style measure (:mod:`stylize.style`) are not
tuned to one artist, with the two real libraries: the Noto faces
(``curves/mappings/noto-arkit-library.json``, Google's animators, Lottie) and
the Flare characters Teddy and Filip (``curves/mappings/flare-arkit-library.json``,
2D, Inc. and JCToon, Flare).  Prints, as Markdown tables:

1. the style distance between libraries: each library against itself split
   in halves by take (median and largest over ``--splits`` seeded random
   splits; the 8 Flare takes have 35 distinct splits), Teddy against Filip,
   Noto against Flare, and the dense real Live Link take (the mocap) against
   each, with the Kolmogorov-Smirnov statistic of every feature;
2. the real take stylized against each library (``stylize(take, library,
   method)``, the command ``toonface stylize --database LIB.json``), and
   the baselines at the same keys (bridge, its gap tolerance bisected to
   the key count; Blender's Decimate keeping every channel's key count,
   unless ``--skip-blender``), each measured against both libraries, on every
   channel of the take and on the channels the library keys;
3. ``--investigate``: where the stylized output's distance to the Noto
   library comes from (issue 13's goal of 0.15): per feature, matched keys
   against bridged ones, the library's channels only, and ``any_channel``;
   what the libraries' holds are made of; and the measure's floor at the
   output's sample size (a third of the Noto library against the rest).

``--plot`` writes the figure of ``benchmarks/stylize.md`` (section "Two
artists").  ``tests/test_two_artists.py`` asserts the properties the tables
show.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from curves.formats import read_take  # noqa: E402
from curves.library import load_default_library, load_flare_library  # noqa: E402
from curves.model import Curve, Take  # noqa: E402
from stylize.compare import bridge_at_keys  # noqa: E402
from stylize.pipeline import stylize  # noqa: E402
from stylize.style import FEATURES, style_distance, style_features  # noqa: E402

TAKE = REPO / "protocol/default/MySlate_3_Jason_Millers_iPhone.csv"
SHORT = {"easing_out_x": "out x", "easing_out_y": "out y", "easing_in_x": "in x", "easing_in_y": "in y",
         "interval_s": "interval", "hold": "hold", "whole_frame": "whole frame",
         "flat_extreme": "flat extreme"}  # fmt: skip


def libraries() -> dict[str, list[Take]]:
    """The two shipped libraries' takes, by name."""
    return {"Noto": list(load_default_library().takes), "Flare": list(load_flare_library().takes)}


def split_halves(takes: list[Take], splits: int, seed: int = 0) -> list[float]:
    """Style distance of one half of the takes to the other, over random splits (all, if fewer)."""
    n = len(takes)
    if math.comb(n, n // 2) // 2 <= 2 * splits:
        # each split once (its half holding take 0)
        picks = [c for c in itertools.combinations(range(n), n // 2) if 0 in c]
    else:
        rng = np.random.default_rng(seed)
        picks = [tuple(rng.permutation(n)[: n // 2]) for _ in range(splits)]
    out = []
    for a in picks:
        left = [takes[i] for i in a]
        right = [takes[i] for i in range(n) if i not in set(a)]
        out.append(style_distance(style_features(left), style_features(right))[0])
    return out


def library_rows(libs: dict[str, list[Take]], mocap: Take, splits: int) -> list[dict]:
    """Rows of table 1: (what, D, per-feature statistics)."""
    feats = {k: style_features(v) for k, v in libs.items()}
    rows = []
    for name, takes in libs.items():
        d = split_halves(takes, splits)
        rows.append({"what": f"{name} halves (median / max of {len(d)} splits)", "d": float(np.median(d)),
                     "max": float(np.max(d)), "per": None})  # fmt: skip
    flare = libs["Flare"]
    teddy = [t for t in flare if t.meta["source"] == "Teddy.flr"]
    filip = [t for t in flare if t.meta["source"] == "Filip.flr"]
    d, per = style_distance(style_features(teddy), style_features(filip))
    rows.append({"what": "Teddy vs Filip (within Flare)", "d": d, "per": per})
    d, per = style_distance(feats["Noto"], feats["Flare"])
    rows.append({"what": "Noto vs Flare", "d": d, "per": per})
    mf = style_features([mocap])
    for name in libs:
        d, per = style_distance(mf, feats[name])
        rows.append({"what": f"mocap vs {name}", "d": d, "per": per})
    return rows


def print_library_table(rows: list[dict]) -> None:
    print("\n## Style distance between libraries and the mocap\n")
    print("| compared | D | " + " | ".join(SHORT[f] for f in FEATURES) + " |")
    print("|---|---|" + "---|" * len(FEATURES))
    for r in rows:
        d = f"{r['d']:.3f}" + (f" / {r['max']:.3f}" if "max" in r else "")
        cells = (
            ["-"] * len(FEATURES)
            if r["per"] is None
            else [f"{r['per'].get(f, float('nan')):.2f}" for f in FEATURES]
        )
        print(f"| {r['what']} | {d} | " + " | ".join(cells) + " |")


def channels_of(takes: list[Take]) -> set[str]:
    return {c for t in takes for c in t.curves}


def measure_both(out: Take, libs: dict[str, list[Take]], feats: dict) -> dict[str, tuple[float, float]]:
    """Style distance of ``out`` to each library: (every channel, the library's channels only)."""
    res = {}
    for name, takes in libs.items():
        d_all = style_distance(style_features([out]), feats[name])[0]
        d_lib = style_distance(style_features([out], channels_of(takes)), feats[name])[0]
        res[name] = (d_all, d_lib)
    return res


def stylize_rows(
    mocap: Take,
    libs: dict[str, list[Take]],
    methods: list[str],
    blender: bool,
    params: dict | None = None,
    repeat: int = 1,
) -> list[dict]:
    """Rows of table 2: the take stylized against each library (with ``params``, the matchers' and
    bridge's), and the baselines at its keys; CPU s the best of ``repeat`` calls."""
    from curves.model import Database

    params = params or {}
    feats = {k: style_features(v) for k, v in libs.items()}
    rows = []
    for db_name, takes in libs.items():
        db = Database(takes)
        for m in methods:
            cpu = math.inf
            for _ in range(repeat):
                t0 = time.process_time()
                out, rep = stylize(mocap, db, m, **params)
                cpu = min(cpu, time.process_time() - t0)
            keys = rep.total.keys_out
            rows.append({"db": db_name, "group": m, "method": m, "keys": keys, "rms": rep.total.rms,
                         "max": rep.total.max_dev, "cpu": cpu, **measure_both(out, libs, feats)})  # fmt: skip
            br, brep = bridge_at_keys(mocap, db, keys, params)
            rows.append({"db": db_name, "group": m, "method": "bridge", "keys": brep.total.keys_out,
                         "rms": brep.total.rms, "max": brep.total.max_dev, "cpu": None,
                         **measure_both(br, libs, feats)})  # fmt: skip
            if blender:
                counts = {n: f.keys_out for n, f in rep.channels.items()}
                dec, drep = stylize(mocap, db, "decimate", keys=counts)
                rows.append({"db": db_name, "group": m, "method": "decimate",
                             "keys": drep.total.keys_out, "rms": drep.total.rms,
                             "max": drep.total.max_dev, "cpu": None,
                             **measure_both(dec, libs, feats)})  # fmt: skip
    return rows


def print_stylize_table(rows: list[dict]) -> None:
    print("\n## The real take stylized against each library, and the baselines at the same keys\n")
    print("Style distance to each library on every channel of the take (on the library's channels only).\n")
    print("| database | keys of | method | keys | RMS | max dev | to Noto | to Flare | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        cpu = "-" if r["cpu"] is None else f"{r['cpu']:.2f}"
        to = [f"{r[k][0]:.3f} ({r[k][1]:.3f})" for k in ("Noto", "Flare")]
        head = f"| {r['db']} | {r['group']} | {r['method']} | {r['keys']} | {r['rms']:.4f} | {r['max']:.3f}"
        print(f"{head} | {to[0]} | {to[1]} | {cpu} |")
    print()
    for g in sorted({r["group"] for r in rows}):
        for db in ("Noto", "Flare"):
            other = "Flare" if db == "Noto" else "Noto"
            me = next(r for r in rows if r["db"] == db and r["group"] == g and r["method"] == g)
            cross = next(r for r in rows if r["db"] == other and r["group"] == g and r["method"] == g)
            base = [r for r in rows if r["db"] == db and r["group"] == g and r["method"] != g]
            closer = all(me[db][0] < b[db][0] for b in base)
            print(f"- {g} against {db}: to {db} {me[db][0]:.3f} vs "
                  + ", ".join(f"{b['method']} {b[db][0]:.3f}" for b in base)
                  + f" -> {'closer' if closer else 'NOT closer'} than the baselines; against {other} it is "
                  f"{cross[db][0]:.3f} to {db} ({cross[db][1]:.3f} on {db}'s channels, "
                  f"{me[db][1]:.3f} stylized against {db})")  # fmt: skip


def _restrict(take: Take, keep) -> Take:
    """A take of the curves' keys that ``keep(name, key_index)`` selects (at least 2 per curve)."""
    curves = {}
    for name, c in take.curves.items():
        keys = [k for i, k in enumerate(c.keys) if keep(name, i)]
        if len(keys) >= 2:
            curves[name] = Curve(name, keys)
    return Take(curves, fps=take.fps)


def investigate(mocap: Take, libs: dict[str, list[Take]], method: str = "distance") -> None:
    """Where the distance of the output to the Noto library comes from (section 3 of the docstring)."""
    from curves.model import Database

    noto = libs["Noto"]
    lib = style_features(noto)
    lib_ch = channels_of(noto)
    out, rep = stylize(mocap, Database(noto), method)
    spans = out.meta.get("matched_spans") or {}

    def in_match(name: str, i: int) -> bool:
        t = out.curves[name].keys[i].time
        return any(a - 1e-9 <= t <= b + 1e-9 for a, b in spans.get(name, []))

    matched = _restrict(out, in_match)
    bridged = _restrict(out, lambda n, i: not in_match(n, i))
    rows = [(f"every channel ({len(out.curves)})", style_features([out])),
            (f"the library's {len(lib_ch)} channels", style_features([out], lib_ch)),
            (f"the take's other {len(set(out.curves) - lib_ch)} channels",
             style_features([out], set(out.curves) - lib_ch)),
            ("keys inside matched spans", style_features([matched])),
            ("keys outside matched spans", style_features([bridged]))]  # fmt: skip
    any_out, _ = stylize(mocap, Database(noto), method, any_channel=True)
    rows.append(("any_channel=True, every channel", style_features([any_out])))
    n_keys = sum(len(c) for c in out.curves.values())
    n_match = sum(len(c) for c in matched.curves.values())
    print(f"\n## Where the {method} output's distance to the Noto library comes from\n")
    print(f"{n_keys} keys, {n_match} of them inside the {rep.total.matches} matched spans.\n")
    print("| keys measured | D | " + " | ".join(SHORT[f] for f in FEATURES) + " |")
    print("|---|---|" + "---|" * len(FEATURES))
    for what, f in rows:
        d, per = style_distance(f, lib)
        print(
            f"| {what} | {d:.3f} | " + " | ".join(f"{per.get(x, float('nan')):.2f}" for x in FEATURES) + " |"
        )
    q = (0.1, 0.25, 0.5, 0.75, 0.9)
    print("\nQuantiles 10/25/50/75/90 % of the features that differ most:\n")
    print("| feature | library | output | inside matched spans |")
    print("|---|---|---|---|")
    for x in ("easing_out_x", "easing_in_x", "interval_s"):
        cells = [" / ".join(f"{v:.2f}" for v in np.quantile(f[x], q)) if f[x].size else "-"
                 for f in (lib, rows[0][1], rows[3][1])]  # fmt: skip
        print(f"| {SHORT[x]} | " + " | ".join(cells) + " |")
    for x in ("hold", "whole_frame", "flat_extreme"):
        cells = [
            f"{f.fraction(x):.2f}" if f.fraction(x) is not None else "-"
            for f in (lib, rows[0][1], rows[3][1])
        ]
        print(f"| {SHORT[x]} (fraction) | " + " | ".join(cells) + " |")


def library_holds(libs: dict[str, list[Take]]) -> None:
    """What the libraries' holds (the style measure's ``hold`` feature) are made of."""
    from curves.library.mapping import channel_ranges
    from stylize.style import HOLD

    ranges = channel_ranges()
    print("\n## What the libraries' holds are\n")
    print("| library | intervals | holds | constant (the artist's hold keys) | flat at the channel's bound "
          "(a rest at 0, or the clamped side of a two-sided feature) | other flat holds |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for name, takes in libs.items():
        tot = hold = const = bound = 0
        for t in takes:
            for n, c in t.curves.items():
                rng = float(np.ptp(c.values))
                tol = HOLD * rng if rng > 0 else 1e-12
                lo, hi = ranges.get(n, (None, None))
                for a, b in zip(c.keys[:-1], c.keys[1:], strict=True):
                    dt, dv = b.time - a.time, b.value - a.value
                    flat = abs(a.out_slope) * dt <= tol and abs(b.in_slope) * dt <= tol
                    tot += 1
                    if a.interpolation == "constant":
                        hold, const = hold + 1, const + 1
                    elif abs(dv) <= tol and (a.interpolation == "linear" or flat):
                        hold += 1
                        bound += lo is not None and min(abs(a.value - lo), abs(a.value - hi)) < 1e-9
        other = hold - const - bound
        print(f"| {name} | {tot} | {hold} ({hold / tot:.0%}) | {const} ({const / tot:.0%}) | "
              f"{bound} ({bound / tot:.0%}) | {other} ({other / tot:.0%}) |")  # fmt: skip


def measure_floor(takes: list[Take], splits: int = 10, seed: int = 1) -> None:
    """A third of the library (about the output's key count) against the other two thirds."""
    rng = np.random.default_rng(seed)
    n = len(takes) // 3
    ds, keys = [], []
    for _ in range(splits):
        idx = rng.permutation(len(takes))
        part = [takes[i] for i in idx[:n]]
        rest = [takes[i] for i in idx[n:]]
        ds.append(style_distance(style_features(part), style_features(rest))[0])
        keys.append(sum(t.key_count for t in part))
    print(f"\nA third of the library ({n} takes, median {np.median(keys):.0f} keys) against the rest: "
          f"D median {np.median(ds):.3f}, largest {max(ds):.3f} ({splits} seeded splits)")  # fmt: skip


def _hold_fractions(takes: list[Take]) -> tuple[float, float]:
    """Fraction of intervals that hold (as :mod:`stylize.style` counts them), and the same without
    the intervals that sit flat at the channel's bound (not constant keys)."""
    from curves.library.mapping import channel_ranges
    from stylize.style import HOLD

    ranges = channel_ranges()
    hold, bound = [], []
    for t in takes:
        for n, c in t.curves.items():
            rng = float(np.ptp(c.values))
            tol = HOLD * rng if rng > 0 else 1e-12
            lo, hi = ranges.get(n, (None, None))
            for a, b in zip(c.keys[:-1], c.keys[1:], strict=True):
                dt, dv = b.time - a.time, b.value - a.value
                flat = abs(a.out_slope) * dt <= tol and abs(b.in_slope) * dt <= tol
                h = a.interpolation == "constant" or (
                    abs(dv) <= tol and (a.interpolation == "linear" or flat)
                )
                at = h and a.interpolation != "constant" and lo is not None
                hold.append(h)
                bound.append(at and min(abs(a.value - lo), abs(a.value - hi)) < 1e-9)
    hs, bs = np.array(hold), np.array(bound)
    return float(hs.mean()), float(hs[~bs].mean())


def hold_without_bounds(mocap: Take, libs: dict[str, list[Take]], methods: list[str]) -> None:
    """How much of the hold statistic the intervals flat at a channel's bound make (both sides)."""
    from curves.model import Database

    noto = libs["Noto"]
    lib_all, lib_rest = _hold_fractions(noto)
    feats = style_features(noto)
    print("\n## The hold statistic without the intervals flat at a channel's bound (Noto)\n")
    print(f"Library: holds {lib_all:.3f} of its intervals, {lib_rest:.3f} of the others.\n")
    print("| method | output holds | without bound-flat | KS hold | KS hold without | D | D without |")
    print("|---|---|---|---|---|---|---|")
    for m in methods:
        out, _ = stylize(mocap, Database(noto), m)
        d, per = style_distance(style_features([out]), feats)
        o_all, o_rest = _hold_fractions([out])
        ks = abs(lib_rest - o_rest)
        print(f"| {m} | {o_all:.3f} | {o_rest:.3f} | {per['hold']:.3f} | {ks:.3f} | {d:.3f} | "
              f"{d - (per['hold'] - ks) / len(per):.3f} |")  # fmt: skip


def plot(
    path: Path, lib_rows: list[dict], sty_rows: list[dict], libs: dict[str, list[Take]], mocap: Take
) -> None:
    """Left: the distances between libraries; middle, right: the stylized outputs' distances to each
    library; bottom: the key-interval distributions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    ax = axes[0]
    labels = [
        r["what"].replace(" (median / max of", "\n(median /max of").replace(" (within Flare)", "")
        for r in lib_rows
    ]
    vals = [r["d"] for r in lib_rows]
    colors = ["#4c72b0", "#dd8452", "#937860", "#55a868", "#c44e52", "#c44e52"]
    ax.barh(range(len(vals)), vals, color=colors[: len(vals)])
    for i, r in enumerate(lib_rows):
        if "max" in r:
            ax.plot([r["max"]], [i], "k|", ms=14)
    ax.set_yticks(range(len(vals)), labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("style distance D (0 = same key statistics)")
    ax.set_title("Libraries against each other and the mocap")
    for k, db in enumerate(("Noto", "Flare")):
        ax = axes[k + 1]
        groups = sorted({r["group"] for r in sty_rows})
        meths = list(dict.fromkeys(r["method"] if r["method"] in ("bridge", "decimate") else "stylized"
                                   for r in sty_rows))  # fmt: skip
        width = 0.8 / (len(meths) + 1)
        for j, meth in enumerate([*meths, "stylized against the other"]):
            ys = []
            for g in groups:
                if meth == "stylized":
                    r = next(r for r in sty_rows if r["db"] == db and r["method"] == g)
                elif meth == "stylized against the other":
                    r = next(r for r in sty_rows if r["db"] != db and r["method"] == g)
                else:
                    r = next(r for r in sty_rows if r["db"] == db and r["group"] == g and r["method"] == meth)
                ys.append(r[db][0])
            ax.bar(np.arange(len(groups)) + j * width, ys, width, label=meth)
        mocap_d = next(r["d"] for r in lib_rows if r["what"] == f"mocap vs {db}")
        half = next(r["d"] for r in lib_rows if r["what"].startswith(f"{db} halves"))
        ax.axhline(mocap_d, color="#c44e52", ls="--", lw=1, label=f"mocap {mocap_d:.2f}")
        ax.axhline(half, color="#4c72b0", ls=":", lw=1, label=f"{db} halves {half:.2f}")
        ax.set_xticks(np.arange(len(groups)) + 0.4 - width / 2, groups)
        ax.set_ylim(0, 0.75)
        ax.set_ylabel(f"style distance to {db}")
        ax.set_title(f"The real take, measured against {db}")
        ax.legend(fontsize=7, loc="upper right", framealpha=1)
    fig.suptitle("Two artists: style distance between the libraries and the mocap, and of the real take "
                 "stylized against each library (benchmarks/two_artists.py)", fontsize=10)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"\nfigure: {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--methods", nargs="+", default=["distance", "sax", "hmm"])
    ap.add_argument("--splits", type=int, default=20, help="random half splits per library")
    ap.add_argument("--skip-blender", action="store_true", help="no Decimate baseline")
    ap.add_argument("--investigate", action="store_true", help="section 3 (issue 13's goal)")
    ap.add_argument("--plot", type=Path, help="write the figure here (PNG)")
    ap.add_argument(
        "--params",
        type=json.loads,
        default={},
        help="stylize parameters (JSON) for the matchers and bridge, e.g. '{\"hold_tolerance\": null}'",
    )
    ap.add_argument("--repeat", type=int, default=1, help="CPU s: best of this many calls")
    args = ap.parse_args()
    print(f"# two artists ({os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at start)")
    if args.params:
        print(f"- stylize parameters: {json.dumps(args.params)}")
    mocap = read_take(TAKE)
    libs = libraries()
    for name, takes in libs.items():
        keys = sum(t.key_count for t in takes)
        print(f"- {name}: {len(takes)} takes, {len(channels_of(takes))} channels, {keys} keys")
    lib_rows = library_rows(libs, mocap, args.splits)
    print_library_table(lib_rows)
    sty_rows = stylize_rows(mocap, libs, args.methods, not args.skip_blender, args.params, args.repeat)
    print_stylize_table(sty_rows)
    if args.investigate:
        investigate(mocap, libs)
        library_holds(libs)
        measure_floor(libs["Noto"])
        hold_without_bounds(mocap, libs, args.methods)
    if args.plot:
        plot(args.plot, lib_rows, sty_rows, libs, mocap)
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
