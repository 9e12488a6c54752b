"""Upper tail of the studentized range distribution, vectorized.

``scipy.stats.studentized_range.sf`` is exact but takes tens of
milliseconds per value; a post hoc table of 14 means has 91 pairs.  Here the
double integral

    P(Q > q) = int_0^inf f_S(s) [1 - W(q s)] ds,
    1 - W(w) = k int phi(z) [Phi(z)^(k-1) - (Phi(z) - Phi(z - w))^(k-1)] dz,

(S = sqrt(chi2_df / df); Hartley 1942, Copenhaver & Holland 1988) is done by
Gauss-Legendre panels, in log s over the chi quantiles 1e-15..1-1e-15 and in
z over [-8.5, 8.5], for all q at once.  The inner integral 1 - W(w) is
tabulated once per k (step 0.004, up to the w beyond which it is below
1e-17; Phi(z) - Phi(z - w), which does not depend on k, once for all k)
and read through a cubic spline; the s nodes are cached per df,
critical values per (k, df, alpha).  Agreement with scipy's exact
``studentized_range`` is tested to 1e-9 absolute (R's ``ptukey`` is itself
only good to about 1e-6).
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from scipy import special

from analysis._dist import chi2_isf, chi2_ppf, norm_isf, norm_pdf

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

_Z_PANELS, _S_PANELS, _NODES = 12, 10, 24
_W_STEP = 0.004


def _w_max(k: int) -> float:
    """A w beyond which P(range of k normals > w) < 1e-17 (Bonferroni over the k(k-1)/2 pairs)."""
    return float(np.sqrt(2.0) * norm_isf(1e-17 / (k * (k - 1)))) + 0.5


@lru_cache(maxsize=8)
def _gauss_panels(lo: float, hi: float, panels: int, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(nodes)
    edges = np.linspace(lo, hi, panels + 1)
    half = np.diff(edges) / 2
    mid = edges[:-1] + half
    return (mid[:, None] + half[:, None] * x).ravel(), (half[:, None] * w).ravel()


@lru_cache(maxsize=256)
def _s_nodes(df: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes s and weights f_S(s) ds of the scale of the studentized range."""
    lo = 0.5 * np.log(chi2_ppf(1e-15, df) / df)
    hi = 0.5 * np.log(chi2_isf(1e-15, df) / df)
    t, wt = _gauss_panels(float(lo), float(hi), _S_PANELS, _NODES)
    s = np.exp(t)
    # log density of S = sqrt(chi2/df), times ds = s dt
    logf = (
        np.log(2.0) + (df / 2) * np.log(df / 2) - special.gammaln(df / 2) + (df - 1) * t - df * s**2 / 2 + t
    )
    return s, wt * np.exp(logf)


@lru_cache(maxsize=1)
def _z_nodes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes z of the inner integral, their weights phi(z) dz, and Phi(z)."""
    z, wz = _gauss_panels(-8.5, 8.5, _Z_PANELS, _NODES)
    return z, norm_pdf(z) * wz, special.ndtr(z)


def _range_sf_from(inner: np.ndarray, k: int) -> np.ndarray:
    """P(range of k standard normals > w) from ``inner = max(Phi(z) - Phi(z - w), 0)`` (a row per w)."""
    _, phi, big = _z_nodes()
    val = big ** (k - 1) - inner ** (k - 1)
    return np.clip(k * (val @ phi), 0.0, 1.0)


def _range_sf(w: np.ndarray, k: int) -> np.ndarray:
    """P(range of k standard normals > w), for an array of w."""
    z, _, big = _z_nodes()
    return _range_sf_from(np.clip(big - special.ndtr(z - w[..., None]), 0, None), k)


_CHUNK = 2000  # rows of w per block of the table (a block of Phi(z) - Phi(z - w) is 4.6 MB)


@lru_cache(maxsize=4)
def _inner_block(b: int) -> np.ndarray:
    """``max(Phi(z) - Phi(z - w), 0)`` for the w of block ``b`` of the grid 0, step, 2 step, ...

    It does not depend on k, so every k's table shares it: element i of
    ``np.arange(0, stop, step)`` is ``i * step`` whatever the stop, so block
    b holds the same w, and each of its rows the same values, as block b of
    any k's own grid.
    """
    z, _, big = _z_nodes()
    w = np.arange(b * _CHUNK, (b + 1) * _CHUNK) * _W_STEP
    return np.clip(big - special.ndtr(z - w[..., None]), 0, None)


@lru_cache(maxsize=64)
def _range_sf_spline(k: int) -> CubicSpline:
    """Cubic spline through P(range of k > w) on the grid 0, step, ... up to ``_w_max(k)``.

    The values are those of ``_range_sf`` on the grid in blocks of ``_CHUNK``
    rows, to the last bit (``tests/test_analysis_posthoc.py`` checks it):
    each block is a slice of the k-free :func:`_inner_block` of the same shape.
    """
    from scipy.interpolate import CubicSpline

    w = np.arange(0.0, _w_max(k) + _W_STEP / 2, _W_STEP)
    blocks = [_inner_block(i // _CHUNK)[: min(_CHUNK, w.size - i)] for i in range(0, w.size, _CHUNK)]
    vals = np.concatenate([_range_sf_from(inner, k) for inner in blocks])
    return CubicSpline(w, vals)


def _range_sf_fast(w: np.ndarray, k: int) -> np.ndarray:
    spline = _range_sf_spline(k)
    top = float(spline.x[-1])
    out = spline(np.clip(w, 0.0, top))
    return np.where(w >= top, 0.0, np.clip(out, 0.0, 1.0))


def studentized_range_sf(q: ArrayLike, k: int, df: float) -> np.ndarray:
    """P(Q_{k,df} > q), the p value of a Newman-Keuls or Tukey comparison.

    Parameters
    ----------
    q : array_like
        Studentized ranges (>= 0).
    k : int
        Number of means the range spans (the step), >= 2.
    df : float
        Degrees of freedom of the error term.

    Returns
    -------
    ndarray
        Upper-tail probabilities, same shape as ``q``.
    """
    q = np.asarray(q, dtype=float)
    if df > 1e5:  # the chi scale is a point mass at 1
        return _range_sf(q, k)
    s, ws = _s_nodes(float(df))
    flat = q.reshape(-1)
    out = _range_sf_fast(flat[:, None] * s[None, :], k) @ ws
    return np.clip(out, 0.0, 1.0).reshape(q.shape)


@lru_cache(maxsize=1024)
def studentized_range_isf(alpha: float, k: int, df: float) -> float:
    """Critical value q such that P(Q_{k,df} > q) = alpha (cached)."""
    from scipy.optimize import brentq

    return float(brentq(lambda x: float(studentized_range_sf(np.array([x]), k, df)[0]) - alpha, 1e-6, 100.0))
