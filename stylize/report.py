"""The figures of a stylization report: keys, reduction, RMS and largest deviation from the mocap.

:func:`deviations` evaluates every stylized curve at the mocap's own key
times (:func:`curves.evaluate.evaluate_curves`, ``Curve.evaluate`` to the
bit); :func:`figures` sums them into a :class:`~data_schema.report.ReportFigures`
for one channel or the whole take.  ``tests/test_stylize.py`` checks the
report against the curves.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from curves.evaluate import evaluate_curves
from curves.model import Curve
from data_schema.report import ReportFigures

__all__ = ["Deviation", "deviations", "figures"]

Deviation = tuple[float, int, float]  # (sum of squares, count, largest absolute deviation)


def deviations(before: Mapping[str, Curve], after: Mapping[str, Curve]) -> dict[str, Deviation]:
    """Per channel of ``before``: the stylized curve's deviation at every mocap key."""
    names = list(before)
    vals = evaluate_curves([after[n] for n in names], [before[n].times for n in names])
    out = {}
    for n, v in zip(names, vals, strict=True):
        d = v - before[n].values
        out[n] = (float(d @ d), int(d.size), float(np.abs(d).max()) if d.size else 0.0)
    return out


def figures(k_in: int, k_out: int, dev: Sequence[Deviation], matches: int, seconds: float) -> ReportFigures:
    """The report figures of keys ``k_in`` -> ``k_out`` with the deviations ``dev`` pooled."""
    sq = sum(x[0] for x in dev)
    n = sum(x[1] for x in dev)
    return ReportFigures(
        keys_in=k_in,
        keys_out=k_out,
        reduction=1.0 - k_out / k_in if k_in else 0.0,
        rms=float(np.sqrt(sq / n)) if n else 0.0,
        max_dev=max((x[2] for x in dev), default=0.0),
        matches=matches,
        seconds=seconds,
    )
