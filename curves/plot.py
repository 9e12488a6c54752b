"""Curves drawn the way an animator reads them: one panel per channel, takes overlaid.

Dense curves (mocap: about a key per frame) are drawn as a line through
their keys; sparse curves (hand-keyed or stylized) are drawn by exact
evaluation, with their keys as dots and their Bezier handles as short
segments, so the before/after of stylization (the paper's Figure 2) shows
both the shape and what an animator would edit.  Time is in seconds, so
takes at different frame rates line up.  ``tests/test_curves_cli.py``
(``test_plot_writes_png_and_svg``) checks that a PNG and an SVG are written.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from common.atomic import atomic_path
from common.errors import ToonfaceError
from curves.model import Curve, Take

__all__ = ["is_dense", "plot_takes"]

FORMATS = (".png", ".svg", ".pdf")
COLOURS = ("#1b6ca8", "#d1495b", "#2e933c", "#edae49", "#6a4c93", "#00798c", "#8d6a5f", "#30343f")


def is_dense(curve: Curve) -> bool:
    """A curve keyed about once a frame or more often (mocap), judged by its median key spacing."""
    if len(curve) < 3:
        return False
    return float(np.median(np.diff(curve.times))) <= 1.0 + 1e-9


def _choose(takes: Mapping[str, Take], channels: Sequence[str] | None, max_channels: int) -> list[str]:
    present: dict[str, None] = {}
    for tk in takes.values():
        present.update(dict.fromkeys(c for c, cu in tk.curves.items() if cu.keys))
    if channels:
        missing = [c for c in channels if c not in present]
        if missing:
            raise ToonfaceError(
                f"no take has channel(s) {', '.join(missing)}; channels are {', '.join(list(present)[:12])}"
                + (" ..." if len(present) > 12 else "")
            )
        return list(channels)
    if not present:
        raise ToonfaceError("nothing to plot: the takes have no keyed channels")
    first = next(iter(takes.values()))

    def spread(name: str) -> float:
        c = first.curves.get(name)
        return float(np.ptp(c.values)) if c is not None and c.keys else 0.0

    # the most active channels of the first take, in their own order
    ranked = sorted(present, key=spread, reverse=True)[:max_channels]
    return [c for c in present if c in ranked]


def _draw(ax, curve: Curve, fps: float, colour: str, label: str, z: int) -> None:
    if is_dense(curve) or len(curve) == 1:
        ax.plot(curve.times / fps, curve.values, color=colour, lw=1.1, label=label, zorder=z)
        return
    n = int(min(4000, max(200, 10 * (curve.end - curve.start))))
    t = np.linspace(curve.start, curve.end, n)
    ax.plot(t / fps, curve.evaluate(t), color=colour, lw=1.4, label=label, zorder=z)
    ax.plot(curve.times / fps, curve.values, "o", ms=3.2, color=colour, mec="white", mew=0.5, zorder=z + 2)
    left, right = curve.handles()
    for i, k in enumerate(curve.keys):
        sides = []
        if i > 0 and curve.keys[i - 1].interpolation == "bezier":
            sides.append(left[i])
        if i < len(curve) - 1 and k.interpolation == "bezier":
            sides.append(right[i])
        for hx, hy in sides:
            ax.plot([k.time / fps, hx / fps], [k.value, hy], color=colour, lw=0.7, alpha=0.8, zorder=z + 1)
            ax.plot([hx / fps], [hy], "s", ms=1.8, color=colour, zorder=z + 1)


def plot_takes(
    takes: Mapping[str, Take],
    out: str | Path,
    channels: list[str] | None = None,
    title: str | None = None,
    max_channels: int = 8,
) -> Path:
    """Plot takes overlaid, one panel per channel; PNG, SVG or PDF by extension.

    Parameters
    ----------
    takes : mapping of str to Take
        Legend name -> take, e.g. ``{"mocap": take, "hmm": stylized}``.
    out : path
        Output file; written atomically.
    channels : list of str, optional
        Channels to draw (default: the ``max_channels`` with the largest
        value range in the first take, in their own order).
    title : str, optional
    max_channels : int
        Cap on the number of panels when ``channels`` is not given.

    Returns
    -------
    Path
        ``out``.
    """
    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise ToonfaceError(
            f"plot format {out.suffix or '(none)'!r} unknown; use {', '.join(FORMATS)}", path=out
        )
    if not takes:
        raise ToonfaceError("nothing to plot: no takes given", path=out)
    chans = _choose(takes, channels, max_channels)

    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 0.6 + 1.55 * len(chans)), layout="constrained")
    axes = fig.subplots(len(chans), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, chans, strict=True):
        for j, (tname, tk) in enumerate(takes.items()):
            c = tk.curves.get(name)
            if c is None or not c.keys:
                continue
            label = f"{tname} ({len(c)} key{'s' if len(c) != 1 else ''})"
            _draw(ax, c, tk.fps, COLOURS[j % len(COLOURS)], label, z=2 + 3 * j)
        ax.set_title(name, loc="left", fontsize=8.5, pad=2)
        ax.tick_params(labelsize=7.5)
        ax.grid(True, lw=0.4, alpha=0.4)
        # above the panel, right of its title: never over the data
        ax.legend(
            fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 0.98), frameon=False,
            ncol=min(3, len(takes)), borderaxespad=0.0, handlelength=1.5,
        )  # fmt: skip
        for side in ("top", "right"):
            ax.spines[side].set_visible(False)
    axes[-1].set_xlabel("time (s)", fontsize=8.5)
    if title:
        fig.suptitle(title, fontsize=10)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=200, format=out.suffix.lower().lstrip("."))
    return out
