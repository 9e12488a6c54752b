"""Gap bridges: the keys that close a span of the motion curve no example segment matched.

The paper deletes uncovered points and does not say how the curve is closed.
:func:`bridge_gap` closes the span ``a..b`` with keys whose ends carry the
performer's value and slope, so the joins with the warped segments stay C1,
in one of two idioms: ``"library"`` (:func:`library_bridge`: keyed as an
animator keys, flat keys where the motion turns, breakdowns where it strays)
or ``"performer"`` (one Hermite interval, breakdowns with the performer's
tangents where it strays more than the tolerance, the compiled
:func:`stylize._warping_kernel.breakdown_frames`).  ``tests/test_warping.py``
checks both against their tolerances and C1 at every key.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from curves.model import NONWEIGHTED, Curve, Key
from stylize._warping_kernel import breakdown_frames
from stylize.motion import MotionCurve
from stylize.segmentation import curve_table

__all__ = ["bridge_gap", "hermite", "library_bridge", "quick_samples"]


def hermite(
    u: NDArray[np.float64], length: float, d0: float, s0: float, d1: float, s1: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Cubic Hermite h(u) on [0, 1] of a span ``length`` frames long, and dh/dt."""
    u2, u3 = u * u, u * u * u
    h = (
        (2 * u3 - 3 * u2 + 1) * d0
        + (u3 - 2 * u2 + u) * length * s0
        + (-2 * u3 + 3 * u2) * d1
        + (u3 - u2) * length * s1
    )
    dh = (
        (6 * u2 - 6 * u) * d0
        + (3 * u2 - 4 * u + 1) * length * s0
        + (-6 * u2 + 6 * u) * d1
        + (3 * u2 - 2 * u) * length * s1
    ) / length
    return h, dh


def quick_samples(keys: list[Key], frames: NDArray[np.float64]) -> NDArray[np.float64]:
    """The keys' curve at ``frames`` from a table of 8 points per frame (for fitting and checks only)."""
    x, y = curve_table(Curve("w", keys), 8.0)
    return np.interp(frames, x, y)


def _mocap_key(motion: MotionCurve, i: int, breakdown: bool = False) -> Key:
    s = float(motion.slope[i])
    return Key(
        motion.start + i,
        float(motion.smooth[i]),
        "bezier",
        s,
        s,
        NONWEIGHTED,
        NONWEIGHTED,
        "aligned",
        breakdown,
    )


def _flat_key(motion: MotionCurve, i: int) -> Key:
    return Key(motion.start + i, float(motion.smooth[i]), "bezier", 0.0, 0.0, tangent_type="flat")


def _extremes(motion: MotionCurve, a: int, b: int, tol: float) -> list[int]:
    """Frames strictly inside ``a``..``b`` where the smoothed mocap turns, each by more than ``tol``."""
    y, s = motion.smooth, motion.slope
    turns = [j if abs(s[j]) <= abs(s[j + 1]) else j + 1
             for j in range(a + 1, b - 1) if s[j] * s[j + 1] < 0]  # fmt: skip
    kept: list[int] = []
    last = float(y[a])
    for j in turns:
        if abs(float(y[j]) - last) > tol and (not kept or j > kept[-1]):
            kept.append(j)
            last = float(y[j])
    return kept


def library_bridge(
    motion: MotionCurve, a: int, b: int, tol: float, max_miss: float | None = None, max_keys: int = 64
) -> list[Key]:
    """A bridge keyed as an animator keys: flat keys where the motion turns, breakdowns where it strays.

    The ends carry the performer's value and slope (C1 joins); every turn of
    the smoothed mocap by more than ``tol`` gets a flat key (an extreme keyed
    flat, so that two close values make a hold); then, while the curve strays
    more than ``tol`` from the smoothed mocap, a breakdown key with the
    performer's slope goes at the frame of largest deviation, for the
    tolerance never closer than 3 frames to another key (so tracker jitter
    on a small channel does not get a key every frame).  With
    ``max_miss``, the curve also stays within it of the raw mocap: a fast
    extreme the smoothing flattens (a blink) is keyed at the raw value.
    """
    keys = {a: _mocap_key(motion, a), b: _mocap_key(motion, b)}
    for j in _extremes(motion, a, b, tol):
        keys[j] = _flat_key(motion, j)
    frames = motion.start + np.arange(a, b + 1.0)
    for _ in range(max_keys):
        ordered = [keys[i] for i in sorted(keys)]
        w = quick_samples(ordered, frames)
        dev = np.abs(w - motion.smooth[a : b + 1]) / tol
        for i in keys:  # no tolerance key closer than 3 frames to another (jitter on a small channel)
            dev[max(0, i - a - 2) : i - a + 3] = 0.0
        if max_miss is not None:  # a miss of the raw mocap is keyed wherever it is
            dev = np.maximum(dev, np.abs(w - motion.p[a : b + 1]) / max_miss)
        dev[[i - a for i in keys]] = 0.0
        j = int(np.argmax(dev))
        if dev[j] <= 1.0:
            break
        key = _mocap_key(motion, a + j, breakdown=True)
        if max_miss is not None and abs(w[j] - motion.p[a + j]) > max_miss:
            key = replace(key, value=float(motion.p[a + j]))
        keys[a + j] = key
    return [keys[i] for i in sorted(keys)]


def bridge_gap(
    motion: MotionCurve,
    a: int,
    b: int,
    gap_tolerance: float | None = None,
    idiom: str = "performer",
    max_miss: float | None = None,
) -> list[Key]:
    """Keys closing samples ``a``..``b`` that no segment matched (module docstring).

    ``idiom="library"`` keys it as :func:`library_bridge` does; ``"performer"``
    puts breakdowns with the performer's tangents where the Hermite bridge
    strays (the compiled :func:`~stylize._warping_kernel.breakdown_frames`).
    """
    if idiom == "library" and gap_tolerance is not None and b - a > 3:
        return library_bridge(motion, a, b, gap_tolerance * motion.range, max_miss)
    mids: list[int] = []
    if gap_tolerance is not None and b - a > 3:
        # breakdowns where the Hermite bridge strays from the smoothed mocap (compiled loop)
        tol = gap_tolerance * motion.range
        mids = breakdown_frames(motion.smooth, motion.slope, a, b, tol).tolist()
    ends = [_mocap_key(motion, b)] if b != a else []
    return [_mocap_key(motion, a)] + [_mocap_key(motion, i, breakdown=True) for i in mids] + ends
