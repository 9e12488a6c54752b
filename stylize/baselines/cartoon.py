"""The Cartoon Animation Filter (Wang, Drucker, Agrawala, Cohen, SIGGRAPH 2006), per channel.

    x*(t) = x(t) - A * sigma^2 * (x conv LoG_sigma)(t)

``LoG_sigma`` is the second derivative of a Gaussian of width ``sigma``,
sampled out to 4 sigma and made to sum to zero (so that a held value and a
straight line pass unchanged), the curve's ends held; it is scaled by
``sigma^2`` so that the amplitude ``A`` is free of units: subtracting the smoothed second derivative
adds the filter's anticipation before a move and its follow-through after
it.  A step of height h gets an overshoot of about 0.24 A h.  The filter is
applied to the mocap sampled at every frame; the key reduction that follows
is Blender's Decimate (:mod:`stylize.baselines.decimate`).
``tests/test_baselines.py`` checks the anticipation, the overshoot and that a
line passes unchanged.
"""

from __future__ import annotations

import numpy as np

from curves.model import Curve, Take

__all__ = ["cartoon_curve", "cartoon_take", "log_filter"]


def cartoon_curve(curve: Curve, fps: float, sigma_s: float, amplitude: float) -> Curve:
    """The filtered curve, one linear key per frame from the curve's first key to its last."""
    n = round(curve.end - curve.start) + 1
    t = curve.start + np.arange(n, dtype=float)
    x = curve.evaluate(t)
    sigma = sigma_s * fps
    y = x - amplitude * sigma**2 * log_filter(x, sigma)
    return Curve.from_samples(curve.name, y, start=curve.start)


def log_filter(x: np.ndarray, sigma: float) -> np.ndarray:
    """``x`` convolved with the zero-sum sampled second derivative of a Gaussian (ends held)."""
    r = max(1, int(np.ceil(4.0 * sigma)))
    u = np.arange(-r, r + 1, dtype=float)
    g = np.exp(-(u**2) / (2 * sigma**2)) / (sigma * np.sqrt(2 * np.pi))
    k = g * (u**2 - sigma**2) / sigma**4
    k -= k.mean()
    padded = np.concatenate([np.full(r, x[0]), x, np.full(r, x[-1])])
    return np.convolve(padded, k, mode="valid")


def cartoon_take(take: Take, sigma_s: float, amplitude: float) -> Take:
    """Every channel of ``take`` through :func:`cartoon_curve`."""
    curves = {n: cartoon_curve(c, take.fps, sigma_s, amplitude) for n, c in take.curves.items()}
    return Take(curves, take.fps, take.rig, dict(take.meta))
