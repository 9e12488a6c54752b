"""Which instants of a take a clip shows (no bpy).

A take's keys are in frames at ``take.fps``; a clip at ``clip_fps`` shows
``n = floor((end - start) * clip_fps / take.fps) + 1`` frames, frame ``i``
at take frame ``start + i * take.fps / clip_fps`` (both ends inclusive, as
``Curve.sample``).  At the take's own rate that is one clip frame per take
frame, so dense mocap plays key by key.  :func:`animation_plan` says when
one Blender animation render (time stretching for the rate) shows exactly
those instants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray

from curves.model import Take


def frame_count(start: float, end: float, take_fps: float, clip_fps: float | None = None) -> int:
    """Number of clip frames at ``clip_fps`` (None: ``take_fps``) of a take spanning ``start``..``end``."""
    fps = take_fps if clip_fps is None else clip_fps
    return math.floor((end - start) * fps / take_fps + 1e-9) + 1


def clip_frame_count(take: Take, clip_fps: float | None = None) -> int:
    """Number of frames of the clip of ``take`` at ``clip_fps`` (None: the take's rate)."""
    return frame_count(take.start, take.end, take.fps, clip_fps)


def clip_frame_times(take: Take, clip_fps: float | None = None) -> NDArray[np.float64]:
    """Take frames (possibly fractional) shown by each clip frame."""
    fps = take.fps if clip_fps is None else clip_fps
    return take.start + np.arange(clip_frame_count(take, fps)) * (take.fps / fps)


@dataclass(frozen=True)
class AnimationPlan:
    """One animation render that shows a clip's frames: scene frames ``first`` .. ``first + count - 1``
    with Blender's time stretching ``frame_map_old = map_old``, ``frame_map_new = map_new``."""

    first: int
    count: int
    map_old: int
    map_new: int


def animation_plan(take: Take, clip_fps: float | None = None) -> AnimationPlan | None:
    """The animation render showing exactly the instants of :func:`clip_frame_times`, or None.

    Blender evaluates scene frame ``f`` of an animation render at
    ``ctime = float32(f) * float32(map_old / map_new)`` (float32 arithmetic);
    the frame-by-frame path evaluates ``frame_set(whole, subframe)`` at
    ``float32(whole) + float32(subframe)``.  A plan is returned only when both
    are, for every clip frame, the same float32 number as the exact instant
    (so the two paths render the same pictures to the bit): the take-to-clip
    rate ratio is a fraction with terms up to 900 (Blender's limit) that
    float32 holds exactly, the first instant is a whole multiple of it, and
    every instant is exact in float32.  60 -> 30 fps (ratio 2), 60 -> 24
    (2.5) and a take's own rate (1) qualify; 60 -> 25 (2.4) does not and is
    rendered frame by frame.  Checked by ``tests/test_render_units.py``
    (the arithmetic) and ``tests/test_render_blender.py`` (both paths give
    the same MP4 bytes).
    """
    fps = take.fps if clip_fps is None else clip_fps
    times = clip_frame_times(take, fps)
    ratio = take.fps / fps
    frac = Fraction(ratio).limit_denominator(900)
    if float(frac) != ratio or not (1 <= frac.numerator <= 900) or float(np.float32(ratio)) != ratio:
        return None
    first = round(times[0] / ratio)
    frames = first + np.arange(len(times))
    exact = frames * ratio  # float64: exact for these small dyadic products, checked below
    blender = np.float32(frames.astype(np.float32) * np.float32(ratio))
    whole = np.floor(times + 1e-9)
    per_frame = whole.astype(np.float32) + np.maximum(times - whole, 0.0).astype(np.float32)
    if not (np.array_equal(exact, times) and np.array_equal(blender.astype(np.float64), times)
            and np.array_equal(per_frame.astype(np.float64), times)):  # fmt: skip
        return None
    return AnimationPlan(int(first), len(times), frac.numerator, frac.denominator)
