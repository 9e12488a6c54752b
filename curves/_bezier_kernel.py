"""Compiled step of :func:`curves.bezier.solve_bezier_u`: one bisection of every bracket.

The exact solve of ``x(u) = t`` bisects each time's bracket 44 times; in numpy each step is
some twenty passes over the times (the cubic ``bezier_point`` in time, the comparison, two
``np.where``).  :func:`bisect_step` does one step in one loop with the same IEEE operations
in the same order: ``x(mid) = (1-mid)**3 x0 + 3 (1-mid)**2 mid x1 + 3 (1-mid) mid**2 x2 +
mid**3 x3``, left to right, squares as products (numpy's ``**2``), and the bracket end that
``x(mid) < t`` moves.  The cubes are passed in, computed by numpy's ``power`` on the same
arrays ``bezier_point`` takes them of: numpy's SIMD ``pow`` differs from the C library's in
the last bit, so compiled code cannot take them itself.

To the bit
    This is the one place where compiled code repeats a numpy form: with the cubes from
    numpy, :func:`bisect_step` moves every bracket exactly as the numpy step
    ``below = bezier_point(x, mid) < t; lo, hi = where(below, mid, lo), where(below, hi, mid)``
    does, so :func:`~curves.bezier.solve_bezier_u` returns the same ``u`` to the bit
    (``tests/test_model.py``, ``test_bezier_solve_equals_its_numpy_form_to_the_bit``),
    and :func:`curves.evaluate.evaluate_curves`, built on the same solve, the same
    values as ``Curve.evaluate`` (``tests/test_curves_evaluate.py``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def bisect_step(
    x: NDArray[np.float64],
    t: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    at: NDArray[np.float64],
    cubes: NDArray[np.float64],
) -> None:
    """Move ``lo[i]`` or ``hi[i]`` to the middle ``at[1, i]``, then put the new middle there, in place.

    ``x`` are the time controls (4, m); ``at`` is ``(1 - mid, mid)`` (2, m) and ``cubes``
    numpy's ``at ** 3`` (module docstring).
    """
    for i in range(t.size):
        mu, u = at[0, i], at[1, i]
        xu = (
            cubes[0, i] * x[0, i]
            + 3 * (mu * mu) * u * x[1, i]
            + 3 * mu * (u * u) * x[2, i]
            + cubes[1, i] * x[3, i]
        )
        if xu < t[i]:
            lo[i] = u
        else:
            hi[i] = u
        mid = 0.5 * (lo[i] + hi[i])
        at[0, i] = 1.0 - mid
        at[1, i] = mid
