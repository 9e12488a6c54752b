"""The baselines that end in Blender's Decimate, ``decimate`` and ``cartoon``, as the pipeline's results.

``decimate`` reduces the mocap itself; ``cartoon`` first runs the Cartoon
Animation Filter (:mod:`stylize.baselines.cartoon`) and reduces the filtered
curves.  Both keep ``params.keys`` keys per channel (an int, or a mapping such
as another run's report gives) or reduce to ``params.error``.  Neither matches,
so every channel reports no matched span.  ``tests/test_baselines.py`` runs both.
"""

from __future__ import annotations

import time

from curves.model import Take
from stylize.baselines.cartoon import cartoon_take
from stylize.baselines.decimate import decimate_takes
from stylize.params import Params
from stylize.report import ChannelResult

__all__ = ["BLENDER_BASELINES", "run_blender_baseline"]

BLENDER_BASELINES: tuple[str, ...] = ("decimate", "cartoon")


def baseline_source(take: Take, method: str, params: Params) -> Take:
    """What Decimate reduces: the mocap, or the mocap through the Cartoon Animation Filter."""
    if method == "cartoon":
        return cartoon_take(take, params.sigma, params.cartoon_amplitude)
    return take


def run_blender_baseline(take: Take, method: str, params: Params, source: str = "") -> list[ChannelResult]:
    """Every channel of ``take`` through ``method`` (one Blender child for the take)."""
    t0 = time.perf_counter()
    src = baseline_source(take, method, params)
    src.meta.setdefault("source", source)
    out = decimate_takes([src], [params.keys], params.error)[0]
    secs = (time.perf_counter() - t0) / max(len(take.curves), 1)
    return [(n, out.curves[n], [], secs) for n in take.curves]
