"""Cubic Bezier segment math behind :meth:`curves.model.Curve.evaluate` and ``Curve.slope``.

A Bezier segment is a cubic Bezier in both time and value, given as control
points ``x`` (time) and ``y`` (value), each shaped ``(4, m)``: one column per
segment.  The value at frame ``t`` is ``y(u)`` at the smallest ``u`` in [0, 1]
with ``x(u) = t``, as Blender 5 evaluates F-curves (``fcurve.evaluate``).

:func:`segment_controls` builds the controls from the keys' slopes and
weights.  A handle reaching past the neighbouring key in time is shortened to
the interval (direction kept), each handle on its own; two handles that
together reach further than the interval are left as they are, so ``x(u)``
can fold back, and then the first crossing counts, as in Blender 5
(measured: it does not apply the proportional ``BKE_fcurve_correct_bezpart``
shortening to such pairs).  After Effects' eases (handles within the
interval) never fold.  :func:`solve_bezier_u` finds that first crossing;
:func:`bezier_point` and :func:`bezier_derivative` evaluate a cubic and its
``d/du`` at ``u``.

Guarantees
    The value at frame ``t`` is Blender 5's ``fcurve.evaluate``
    (``tests/test_blender_eval.py``, ``test_evaluate_matches_blender``), equals
    dense sampling of the Bezier and takes the first crossing of folded
    handles (``tests/test_model.py``, ``test_bezier_matches_dense_sampling``,
    ``test_overlapping_handles_take_the_first_crossing``), and ``slope`` is the
    derivative of ``evaluate`` (``test_slope_is_the_derivative_of_evaluate``).
    The bisection inside :func:`solve_bezier_u` is compiled;
    :mod:`curves._bezier_kernel` says how it keeps numpy's result to the bit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["bezier_derivative", "bezier_point", "segment_controls", "solve_bezier_u"]


def segment_controls(
    t0: NDArray[np.float64],
    t1: NDArray[np.float64],
    v0: NDArray[np.float64],
    v1: NDArray[np.float64],
    w_out: NDArray[np.float64],
    s_out: NDArray[np.float64],
    w_in: NDArray[np.float64],
    s_in: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Control points (time, value), each shaped (4, m), of the segments from ``(t0, v0)`` to ``(t1, v1)``.

    ``w_out``/``s_out`` are the leaving key's out weight and slope, ``w_in``/``s_in``
    the arriving key's in weight and slope (:class:`curves.model.Key`).  A weight
    above 1 is clamped to 1: the handle ends at the neighbouring key's time
    (``tests/test_model.py``, ``test_overlapping_handles_take_the_first_crossing``).
    """
    d = t1 - t0
    # Blender 5 shortens a handle that reaches past the neighbouring key
    # (in time) to the interval, keeping its direction; each on its own.
    a = np.minimum(w_out, 1.0) * d  # out handle length in time
    b = np.minimum(w_in, 1.0) * d  # in handle length in time
    x = np.stack([t0, t0 + a, t1 - b, t1])
    y = np.stack([v0, v0 + s_out * a, v1 - s_in * b, v1])
    return x, y


def bezier_point(c: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cubic Bezier with control values ``c`` (shape (4, m)) at parameters ``u``."""
    mu = 1.0 - u
    return mu**3 * c[0] + 3 * mu**2 * u * c[1] + 3 * mu * u**2 * c[2] + u**3 * c[3]


def bezier_derivative(c: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """d/du of the cubic Bezier with control values ``c`` (shape (4, m)) at ``u``."""
    mu = 1.0 - u
    return 3 * mu**2 * (c[1] - c[0]) + 6 * mu * u * (c[2] - c[1]) + 3 * u**2 * (c[3] - c[2])


def solve_bezier_u(
    x: NDArray[np.float64], t: NDArray[np.float64], rows: NDArray[np.int64] | None = None
) -> NDArray[np.float64]:
    """Smallest ``u`` in [0, 1] with ``x(u) = t`` for cubic Beziers in time, vectorized.

    ``x(0) <= t <= x(1)``.  The first crossing is bracketed on a grid of 32
    cells (``x(u)`` may fold back when handles overlap in time; a fold
    narrower than a cell is not seen), then bisected and polished by Newton
    steps kept inside the bracket; accurate to ~1e-14 in ``u``.

    ``x`` holds one Bezier per time of ``t`` (shape (4, m)), or with ``rows``
    one per interval (shape (4, k)), time ``i`` then lying in interval
    ``rows[i]``: the grid is evaluated once per interval instead of once per
    time, every value elementwise as without ``rows``, so the same ``u``
    (``tests/test_model.py``, ``test_bezier_solve_equals_its_numpy_form_to_the_bit``).
    """
    # compiled step imported here, not at module level: every stage imports the model,
    # and only a Bezier solve needs numba (about 0.2 s to import)
    from curves._bezier_kernel import bisect_step

    grid = np.linspace(0.0, 1.0, 33)
    xg = bezier_point(x[:, :, None], grid[None, :])  # (m, 33), or (k, 33) per interval
    if rows is not None:
        xg, x = xg[rows], x[:, rows]
    reached = xg >= t[:, None]
    j = np.where(reached.any(axis=1), np.argmax(reached, axis=1), 32)
    lo = grid[np.maximum(j - 1, 0)]
    hi = grid[j]
    mid = 0.5 * (lo + hi)
    at = np.stack([1.0 - mid, mid])  # (1 - mid, mid) of every bracket
    cubes = np.empty_like(at)
    for _ in range(44):  # 2**-5 * 2**-44 ~ 6e-15, then Newton polishes
        # x(mid) < t moves lo, else hi: a compiled loop given numpy's cubes (curves._bezier_kernel)
        bisect_step(x, t, lo, hi, at, np.power(at, 3, out=cubes))
    u = 0.5 * (lo + hi)
    for _ in range(2):
        dx = bezier_derivative(x, u)
        fx = bezier_point(x, u) - t
        step = np.where(np.abs(dx) > 1e-12, fx / np.where(np.abs(dx) > 1e-12, dx, 1.0), 0.0)
        u = np.clip(u - step, lo, hi)
    return u
