"""Statistics of a library: keys, faces, intervals and holds per channel and in all.

:func:`library_stats` counts, for every channel, its keys, the faces (takes)
that key it, the segments by interpolation (a hold is a ``constant``
segment: a Lottie ``h: 1`` key), the key intervals in frames (min, median,
mean, max) and their total in seconds; and the same pooled over channels,
with the takes per emotion.  ``tests/test_library.py``,
``test_stats_count_what_is_there``, checks the counts on a hand-made library.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from curves.arkit import ARKIT_SHAPES, LIVELINK_ROTATIONS
from curves.model import Take

ORDER = {n: i for i, n in enumerate((*ARKIT_SHAPES, *LIVELINK_ROTATIONS))}

__all__ = ["format_stats", "library_stats"]


def _intervals(dts: list[float], fpss: list[float]) -> dict[str, Any]:
    if not dts:
        return {"count": 0}
    d = np.asarray(dts)
    return {
        "count": int(d.size),
        "min_frames": float(d.min()),
        "median_frames": float(np.median(d)),
        "mean_frames": float(d.mean()),
        "max_frames": float(d.max()),
        "total_s": float(np.sum(d / np.asarray(fpss))),
    }


def library_stats(takes: Sequence[Take]) -> dict[str, Any]:
    """Per-channel (ARKit order, then custom channels by name) and total counts; plain JSON types."""
    per: dict[str, dict[str, Any]] = {}
    raw: dict[str, tuple[list[float], list[float]]] = {}
    for tk in takes:
        for name, c in tk.curves.items():
            s = per.setdefault(name, {"keys": 0, "faces": 0, "constant": 0, "linear": 0, "bezier": 0})
            s["keys"] += len(c)
            s["faces"] += 1
            for k in c.keys[:-1]:
                s[k.interpolation] += 1
            dts, fps = raw.setdefault(name, ([], []))
            dts += np.diff(c.times).tolist()
            fps += [tk.fps] * max(0, len(c) - 1)
    channels = {}
    for name in sorted(per, key=lambda n: (ORDER.get(n, len(ORDER)), n)):
        s = per[name]
        segs = s["constant"] + s["linear"] + s["bezier"]
        channels[name] = {**s, "hold_fraction": s["constant"] / segs if segs else 0.0,
                          "intervals": _intervals(*raw[name])}  # fmt: skip
    all_dt = [x for d, _ in raw.values() for x in d]
    all_fps = [x for _, f in raw.values() for x in f]
    totals = {k: sum(s[k] for s in per.values()) for k in ("keys", "constant", "linear", "bezier")}
    segs = totals["constant"] + totals["linear"] + totals["bezier"]
    emotions: dict[str, int] = {}
    for tk in takes:
        e = str(tk.meta.get("emotion", "unlabelled"))
        emotions[e] = emotions.get(e, 0) + 1
    return {
        "faces": len(takes),
        "channels": len(per),
        "curves": sum(s["faces"] for s in per.values()),
        **totals,
        "hold_fraction": totals["constant"] / segs if segs else 0.0,
        "seconds": float(sum(tk.duration for tk in takes)),
        "emotions": dict(sorted(emotions.items())),
        "intervals": _intervals(all_dt, all_fps),
        "per_channel": channels,
    }


def format_stats(stats: dict[str, Any]) -> str:
    """A plain-text table of :func:`library_stats` (what ``toonface library info`` prints)."""
    iv = stats["intervals"]
    lines = [
        f"{stats['faces']} faces, {stats['channels']} channels, {stats['curves']} curves, "
        f"{stats['keys']} keys ({stats['seconds']:.1f} s of animation); segments: {stats['bezier']} bezier, "
        f"{stats['linear']} linear, {stats['constant']} holds ({100 * stats['hold_fraction']:.1f} %)",
        "emotions: " + ", ".join(f"{k} {v}" for k, v in stats["emotions"].items()),
    ]
    if iv["count"]:
        lines.append(f"key intervals (frames): min {iv['min_frames']:.3g}, median {iv['median_frames']:.3g}, "
                     f"mean {iv['mean_frames']:.3g}, max {iv['max_frames']:.3g}")  # fmt: skip
    width = max([7, *(len(c) for c in stats["per_channel"])])
    lines.append(
        f"{'channel':<{width}}  {'faces':>5}  {'keys':>5}  {'holds':>5}  {'median dt':>9}  {'mean dt':>7}"
    )
    for name, s in stats["per_channel"].items():
        c = s["intervals"]
        med = f"{c['median_frames']:.3g}" if c["count"] else "-"
        mean = f"{c['mean_frames']:.3g}" if c["count"] else "-"
        lines.append(
            f"{name:<{width}}  {s['faces']:>5}  {s['keys']:>5}  {s['constant']:>5}  {med:>9}  {mean:>7}"
        )
    return "\n".join(lines)
