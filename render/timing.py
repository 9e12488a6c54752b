"""Which instants of a take a clip shows (no bpy).

A take's keys are in frames at ``take.fps``; a clip at ``clip_fps`` shows
``n = floor((end - start) * clip_fps / take.fps) + 1`` frames, frame ``i``
at take frame ``start + i * take.fps / clip_fps`` (both ends inclusive, as
``Curve.sample``).  At the take's own rate that is one clip frame per take
frame, so dense mocap plays key by key.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from curves.model import Take


def clip_frame_count(take: Take, clip_fps: float | None = None) -> int:
    """Number of frames of the clip of ``take`` at ``clip_fps`` (None: the take's rate)."""
    fps = take.fps if clip_fps is None else clip_fps
    return math.floor((take.end - take.start) * fps / take.fps + 1e-9) + 1


def clip_frame_times(take: Take, clip_fps: float | None = None) -> NDArray[np.float64]:
    """Take frames (possibly fractional) shown by each clip frame."""
    fps = take.fps if clip_fps is None else clip_fps
    return take.start + np.arange(clip_frame_count(take, fps)) * (take.fps / fps)
