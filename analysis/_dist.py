"""The few distribution functions the analysis needs, straight from ``scipy.special``.

``scipy.stats`` takes about a second to import (every distribution class, its
docstrings); the tables need only F and chi-square tails and two normal
functions.  Each function here is what the ``scipy.stats`` method computes
for a standard (loc 0, scale 1) distribution: the same ``scipy.special``
call behind the same edge cases (NaN for invalid parameters or a NaN
argument, 1 below the support, 0 at infinity), so its values are the same
to the last bit; ``tests/test_analysis_dist.py`` compares them with
``scipy.stats`` on random and edge-case inputs.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy import special

_SQRT_2PI = np.sqrt(2 * np.pi)  # the constant scipy.stats.norm.pdf divides by


def f_sf(x: float, dfn: float, dfd: float) -> float:
    """``scipy.stats.f.sf(x, dfn, dfd)``: P(F > x) for F with (dfn, dfd) degrees of freedom."""
    return _tail(special.fdtrc, x, dfn, dfd)


def chi2_sf(x: float, df: float) -> float:
    """``scipy.stats.chi2.sf(x, df)``: P(X > x) for chi-square X with df degrees of freedom."""
    return _tail(special.chdtrc, x, df)


def _tail(fn, x: float, *dfs: float) -> float:
    x = float(x)
    if math.isnan(x) or not all(d > 0 for d in dfs):  # scipy's badvalue (NaN degrees fail d > 0 too)
        return float("nan")
    if x <= 0:  # at or below the support's lower end
        return 1.0
    if math.isinf(x):
        return 0.0
    return float(fn(*dfs, x))


def chi2_ppf(q: float, df: float) -> float:
    """``scipy.stats.chi2.ppf(q, df)`` for 0 < q < 1 and df > 0 (the only use: the quadrature's limits)."""
    return float(2 * special.gammaincinv(df / 2, q))


def chi2_isf(q: float, df: float) -> float:
    """``scipy.stats.chi2.isf(q, df)`` for 0 < q < 1 and df > 0."""
    return float(special.chdtri(df, q))


def norm_isf(q: float) -> float:
    """``scipy.stats.norm.isf(q)`` for 0 < q < 1."""
    return float(-special.ndtri(q))


def norm_pdf(x: ArrayLike) -> np.ndarray:
    """``scipy.stats.norm.pdf(x)`` of a finite array."""
    x = np.asarray(x, dtype=float)
    return np.exp(-(x**2) / 2.0) / _SQRT_2PI
