"""The baselines that end in Blender's Decimate, ``decimate`` and ``cartoon``, as the pipeline's results.

``decimate`` reduces the mocap itself; ``cartoon`` first runs the Cartoon
Animation Filter (:mod:`stylize.baselines.cartoon`) and reduces the filtered
curves.  Both keep ``params.keys`` keys per channel (an int, or a mapping such
as another run's report gives) or reduce to ``params.error``.  Neither matches,
so every channel reports no matched span.  ``tests/test_baselines.py`` runs both.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from curves.model import Take
from stylize.baselines.cartoon import cartoon_take
from stylize.baselines.decimate import decimate_takes
from stylize.params import Params
from stylize.report import ChannelResult

__all__ = ["BLENDER_BASELINES", "run_blender_baseline", "run_blender_baselines"]

BLENDER_BASELINES: tuple[str, ...] = ("decimate", "cartoon")


def baseline_source(take: Take, method: str, params: Params) -> Take:
    """What Decimate reduces: the mocap, or the mocap through the Cartoon Animation Filter."""
    if method == "cartoon":
        return cartoon_take(take, params.sigma, params.cartoon_amplitude)
    return take


def run_blender_baseline(take: Take, method: str, params: Params, source: str = "") -> list[ChannelResult]:
    """Every channel of ``take`` through ``method`` (one Blender child for the take)."""
    return run_blender_baselines(take, [(method, params)], source)[0]


def run_blender_baselines(
    take: Take, requests: Sequence[tuple[str, Params]], source: str = ""
) -> list[list[ChannelResult]]:
    """Each ``(method, params)`` on ``take``, all in one Blender child (the protocol's many baselines)."""
    t0 = time.perf_counter()
    sources = []
    for method, params in requests:
        src = baseline_source(take, method, params)
        src.meta.setdefault("source", source)
        sources.append(src)
    outs = decimate_takes(sources, [p.keys for _, p in requests], [p.error for _, p in requests])
    secs = (time.perf_counter() - t0) / max(len(take.curves) * len(requests), 1)
    return [[(n, out.curves[n], [], secs) for n in take.curves] for out in outs]
