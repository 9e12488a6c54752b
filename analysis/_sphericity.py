"""Sphericity of a within-subject effect: Mauchly's test and the epsilons.

All three take the error SSP matrix of the effect's orthonormal contrasts
(``E``, k x k, from the participant-within-group residuals) and the error
degrees of freedom of the between-subject model.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from analysis._dist import chi2_sf


def mauchly(sspe: np.ndarray, error_df: int, n_cells: int | None = None) -> tuple[float, float]:
    """Mauchly's W and its p value, as R's ``mauchly.test`` computes them.

    Parameters
    ----------
    sspe : ndarray, shape (k, k)
        Error SSP matrix of orthonormal contrasts of the effect.
    error_df : int
        Residual degrees of freedom of the between-subject model (N - groups).
    n_cells : int, optional
        Number of within cells of the whole design.  R's ``mauchly.test``
        (and car) put it, not k, in one term of Box's correction
        (``3 * p + 2`` in ``w2``); pass it to reproduce R to the last digit.
        Default k, the textbook formula.

    Returns
    -------
    W, p : float
        ``W = det(E) / (tr(E) / k) ** k``; p from the chi-square approximation
        with Box's second-order correction (Anderson 1958, 8.6).

    References
    ----------
    Mauchly, J. W. (1940). Significance test for sphericity of a normal
    n-variate distribution. *Ann. Math. Statist.* 11, 204-209.
    """
    k = sspe.shape[0]
    if k < 2:
        return float("nan"), float("nan")
    sign, logdet = np.linalg.slogdet(sspe)
    tr = np.trace(sspe)
    if sign <= 0 or tr <= 0:
        return float("nan"), float("nan")
    log_w = logdet - k * np.log(tr / k)
    n = error_df
    p_all = k if n_cells is None else n_cells
    rho = 1 - (2 * k**2 + k + 2) / (6 * k * n)
    w2 = (k + 2) * (k - 1) * (k - 2) * (2 * k**3 + 6 * k**2 + 3 * p_all + 2) / (288 * (n * k * rho) ** 2)
    z = -n * rho * log_w
    f = k * (k + 1) / 2 - 1
    pr1 = chi2_sf(z, f)
    pr2 = chi2_sf(z, f + 4)
    return float(np.exp(log_w)), float(pr1 + w2 * (pr2 - pr1))


def gg_epsilon(sspe: np.ndarray) -> float:
    """Greenhouse-Geisser epsilon, ``(sum l)^2 / (k sum l^2)`` over the eigenvalues of E.

    References
    ----------
    Greenhouse, S. W., & Geisser, S. (1959). On methods in the analysis of
    profile data. *Psychometrika* 24, 95-112.
    """
    k = sspe.shape[0]
    if k < 2:
        return float("nan")
    lam = np.linalg.eigvalsh((sspe + sspe.T) / 2)
    if lam.sum() <= 0:
        return float("nan")
    lam = lam / lam.sum()
    return float(1.0 / (k * np.sum(lam**2)))


def hf_epsilon(
    gg: float, error_df: int, k: int, n_groups: int = 1, form: Literal["lecoutre", "1976"] = "lecoutre"
) -> float:
    """Huynh-Feldt epsilon (not capped at 1; corrected p values use ``min(1, eps)``).

    Parameters
    ----------
    gg : float
        Greenhouse-Geisser epsilon.
    error_df : int
        N - groups.
    k : int
        Degrees of freedom of the effect (number of orthonormal contrasts).
    n_groups : int
        Number of between-subject groups (only the 1976 form uses it).
    form : {"lecoutre", "1976"}
        ``"lecoutre"`` is R's (car, afex, SPSS since Lecoutre 1991):
        ``((df + 1) k gg - 2) / (k (df - k gg))``; ``"1976"`` is Huynh &
        Feldt's original with N = df + groups in place of df + 1.

    References
    ----------
    Huynh, H., & Feldt, L. S. (1976). Estimation of the Box correction for
    degrees of freedom from sample data in randomized block and split-plot
    designs. *J. Educ. Stat.* 1, 69-82.
    Lecoutre, B. (1991). A correction for the epsilon approximate test in
    repeated measures designs with two or more independent groups. *J. Educ.
    Stat.* 16, 371-372.
    """
    if k < 2 or not np.isfinite(gg):
        return float("nan")
    n_eff = error_df + 1 if form == "lecoutre" else error_df + n_groups
    return float((n_eff * k * gg - 2) / (k * (error_df - k * gg)))
