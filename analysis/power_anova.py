"""The mixed ANOVA of many simulated studies at once: type 3, Greenhouse-Geisser, vectorized over studies.

The same model as :func:`analysis.fit_mixed_anova` (the multivariate linear
model of the participants' cell means; orthonormal within contrasts
``P_W``, sum-coded between columns), for a batch of studies that share one
design: the same participants' groups and the same cells, only the data
differ.  For every within term W and between term B (the intercept or the
one between factor)::

    Z = Y P_W                              (studies x participants x k_W)
    SS_BW  = tr(Z' (H_full - H_without_B) Z)
    SSE_W  = tr(Z' (I - H_full) Z)
    F = (SS_BW / (df_B k_W)) / (SSE_W / (df_E k_W))
    eps_GG = tr(E)^2 / (k_W tr(E^2)),  E = Z' (I - H_full) Z

so a whole batch costs a few ``einsum`` calls instead of a fit per study.
``tests/test_power_anova.py`` checks F, df, p, the GG epsilon and p on random
data against :func:`analysis.mixed_anova` (itself checked against R's afex).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from analysis._anova import orthonormal_contrasts, sum_coding
from common.errors import ToonfaceError

__all__ = ["BatchEffect", "batch_mixed_anova"]


@dataclass(frozen=True)
class BatchEffect:
    """One effect's test in every study of a batch (arrays of length ``studies``)."""

    effect: str
    df1: float
    df2: float
    F: NDArray[np.float64]
    p: NDArray[np.float64]
    eps_gg: NDArray[np.float64]  # NaN for a term of one df per participant (k_W = 1)
    p_gg: NDArray[np.float64]  # the uncorrected p where eps_gg is NaN


def _hat(x: NDArray[np.float64]) -> NDArray[np.float64]:
    if x.shape[1] == 0:
        return np.zeros((x.shape[0], x.shape[0]))
    q, _ = np.linalg.qr(x)
    return q @ q.T


def batch_mixed_anova(
    y: NDArray[np.float64],
    within: Mapping[str, int],
    between: tuple[str, NDArray[np.int_]] | None = None,
) -> dict[str, BatchEffect]:
    """Type 3 mixed ANOVA of every study in ``y``.

    Parameters
    ----------
    y : ndarray, shape (studies, participants, cells)
        Participants' cell means; cells in ``itertools.product`` order of
        ``within`` (first factor slowest), as :class:`analysis.CellMeans`.
    within : mapping
        Within factor -> number of levels, in the cells' order.
    between : (name, codes), optional
        One between factor: its name and each participant's group code
        0..g-1 (every group non-empty).

    Returns
    -------
    dict
        Effect name (factors joined by ':', between first, as
        :func:`analysis.mixed_anova` names them) -> :class:`BatchEffect`.
    """
    y = np.asarray(y, float)
    if y.ndim != 3:
        raise ToonfaceError(f"y must be (studies, participants, cells), not shape {y.shape}")
    s, n, cells = y.shape
    levels = dict(within)
    if int(np.prod(list(levels.values()) or [1])) != cells:
        raise ToonfaceError(
            f"{cells} cells, but the within factors {levels} make {np.prod(list(levels.values()))}"
        )
    cols = [np.ones((n, 1))]
    bterms: list[tuple[tuple[str, ...], NDArray[np.int_]]] = [((), np.array([0]))]
    if between is not None:
        name, codes = between
        codes = np.asarray(codes, int)
        g = int(codes.max()) + 1
        if codes.shape != (n,) or len(set(codes.tolist())) != g:
            raise ToonfaceError(f"between factor {name!r}: every group 0..{g - 1} needs a participant")
        cols.append(sum_coding(codes, g))
        bterms.append(((name,), np.arange(1, g)))
    x = np.hstack(cols)
    error_df = n - x.shape[1]
    if error_df < 1:
        raise ToonfaceError(f"{n} participants leave no error df for {x.shape[1]} between columns")
    h_full = _hat(x)
    resid = np.eye(n) - h_full
    effect_of = {t: h_full - _hat(np.delete(x, c, axis=1)) for t, c in bterms}
    names = list(levels)
    out: dict[str, BatchEffect] = {}
    for r in range(len(names) + 1):
        for w in itertools.combinations(names, r):
            p_w = np.ones((1, 1))
            for f in names:
                k_f = levels[f]
                m = orthonormal_contrasts(k_f) if f in w else np.ones((k_f, 1)) / np.sqrt(k_f)
                p_w = np.kron(p_w, m)
            k = p_w.shape[1]
            if k == 0:
                continue  # a factor of one level has no contrast
            z = y @ p_w
            rz = np.einsum("ij,sjk->sik", resid, z)
            e = np.einsum("sik,sil->skl", z, rz)
            sse = np.einsum("skk->s", e)
            if k >= 2:
                eps = np.einsum("skk->s", e) ** 2 / (k * np.einsum("skl,slk->s", e, e))
            else:
                eps = np.full(s, np.nan)
            for b, bc in bterms:
                if not b and not w:
                    continue
                ss = np.einsum("sik,ij,sjk->s", z, effect_of[b], z)
                df1, df2 = float(len(bc) * k), float(error_df * k)
                with np.errstate(divide="ignore", invalid="ignore"):
                    f_val = (ss / df1) / (sse / df2)
                p = stats.f.sf(f_val, df1, df2)
                p_gg = stats.f.sf(f_val, eps * df1, eps * df2) if k >= 2 else p
                label = ":".join([*b, *w])
                out[label] = BatchEffect(label, df1, df2, f_val, p, eps, p_gg)
    return out


def effect_names(within: Sequence[str], between: str | None) -> list[str]:
    """The effects :func:`batch_mixed_anova` reports for factors of two or more levels, in its order."""
    out = []
    for r in range(len(within) + 1):
        for w in itertools.combinations(within, r):
            for b in [()] + ([(between,)] if between else []):
                if b or w:
                    out.append(":".join([*b, *w]))
    return out
