"""Newman-Keuls comparisons of the means of any effect, repeated-measures style.

The paper: "For all post hoc analysis, Newman-Keuls tests were conducted for
a comparison of means."  As Statistica and Winer (1991, sec. 3.10 and 7.4)
do it for repeated measures, the error term of an effect's comparisons is
the error that tests the effect in the ANOVA (its own stratum: participants
x the effect's within factors, within groups; participants within groups
for between effects), so the means of a within effect are compared with
their within-subject error, not a between-groups one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd

from analysis._anova import AnovaFit, fit_mixed_anova
from analysis._design import cell_means
from analysis._ptukey import studentized_range_sf
from common.errors import ToonfaceError


@dataclass
class NewmanKeuls:
    """Newman-Keuls comparisons of one effect's means.

    Attributes
    ----------
    effect : str
        The effect, factors joined by ':' (as in the ANOVA table).
    factors : list of str
    error_ms, error_df : float
        Error term of the comparisons.
    means : DataFrame
        One row per level combination, columns the factors, ``mean``, ``n``
        (participant cell means averaged), ``rank`` (1 = lowest), in ascending order.
    pairs : DataFrame
        Every pair: ``a``, ``b`` (row labels into ``means``), ``diff`` (a - b,
        a the higher), ``se``, ``q``, ``step``, ``df``, ``p``, ``significant``
        (stepwise decision at ``alpha``).
    alpha : float
    """

    effect: str
    factors: list[str]
    error_ms: float
    error_df: float
    means: pd.DataFrame
    pairs: pd.DataFrame
    alpha: float

    def levels(self, label: int) -> dict[str, object]:
        """Levels of the factors for a ``means`` row label."""
        return {f: self.means.loc[label, f] for f in self.factors}

    def homogeneous_subsets(self) -> list[list[int]]:
        """Maximal runs of ordered means whose extremes the stepwise test does not separate.

        Returns lists of ``means`` row labels (ascending means), as SPSS prints
        "homogeneous subsets" for S-N-K.
        """
        order = list(self.means.index)
        sig = {(r.a, r.b): r.significant for r in self.pairs.itertuples()}
        sig.update({(b, a): s for (a, b), s in list(sig.items())})
        runs = []
        for i in range(len(order)):
            j = i
            while j + 1 < len(order) and not sig[(order[i], order[j + 1])]:
                j += 1
            runs.append((i, j))
        maximal = [r for r in runs if not any(o != r and o[0] <= r[0] and r[1] <= o[1] for o in runs)]
        return [order[i : j + 1] for i, j in sorted(set(maximal))]

    def to_dict(self) -> dict:
        """The posthoc JSON (schema ``data_schema/posthoc.schema.json``)."""

        # every pair names two means: look each mean's levels up once, not per mention
        rows = self.means[self.factors].itertuples(index=False)
        plain = {
            i: {f: _plain(v) for f, v in zip(self.factors, r, strict=True)}
            for i, r in zip(self.means.index, rows, strict=True)
        }

        def lv(label):
            return dict(plain[label])

        return {
            "effect": self.effect,
            "error": {"ms": self.error_ms, "df": self.error_df},
            "alpha": self.alpha,
            "means": [
                {"levels": lv(i), "mean": float(r["mean"]), "n": int(r["n"])}
                for i, r in self.means.iterrows()
            ],
            "pairs": [
                {
                    "a": lv(r.a),
                    "b": lv(r.b),
                    "diff": float(r.diff),
                    "se": float(r.se),
                    "q": float(r.q),
                    "step": int(r.step),
                    "df": float(r.df),
                    "p": float(r.p),
                    "significant": bool(r.significant),
                }
                for r in self.pairs.itertuples()
            ],
            "homogeneous_subsets": [[lv(i) for i in s] for s in self.homogeneous_subsets()],
        }


def _plain(v):
    return v.item() if hasattr(v, "item") else v


def effect_means(fit: AnovaFit, factors: Sequence[str]) -> pd.DataFrame:
    """Observed means of the participants' cell means for each level combination of ``factors``.

    Each participant's mean over the other within factors is one value; a
    level combination's mean averages those values over the participants in
    it (all participants, or those of the between group).  ``n`` counts the
    participant cell means behind it (participants x cells of the other
    within factors), the n of Winer's standard error sqrt(MS_error / n), so
    that for two means q^2 / 2 is the ANOVA's F.
    """
    cells = fit.cells
    wf = [f for f in factors if f in cells.within_levels]
    bf = [f for f in factors if f in cells.between_levels]
    cols = pd.MultiIndex.from_tuples(cells.cells(), names=cells.within) if cells.within else None
    y = pd.DataFrame(cells.y, index=pd.Index(cells.subjects, name="_subject"), columns=cols)
    if wf:
        per = y.T.groupby(level=wf, sort=False).mean().T  # participants x wf levels
        per = per.stack(level=list(range(len(wf))), future_stack=True).rename("value").reset_index()
    else:
        per = y.mean(axis=1).rename("value").reset_index()
    per = per.join(cells.between[bf], on="_subject") if bf else per
    out = per.groupby(factors, sort=False)["value"].agg(mean="mean", n="size").reset_index()
    # each participant's value averages the cells of the other within factors
    out["n"] *= int(np.prod([len(lv) for f, lv in cells.within_levels.items() if f not in wf]))
    levels = {**cells.within_levels, **cells.between_levels}
    for f in factors:
        out[f] = pd.Categorical(out[f], categories=levels[f])
    out = out.sort_values(list(factors)).reset_index(drop=True)
    for f in factors:
        out[f] = out[f].astype(object)
    return out


def newman_keuls_fit(fit: AnovaFit, effect: str, alpha: float = 0.05) -> NewmanKeuls:
    """Newman-Keuls on a fitted ANOVA (see :func:`newman_keuls`)."""
    row = fit.row(effect)
    factors = list(row["factors"])
    means = effect_means(fit, factors)
    return compare_means(means, factors, float(row["ms_error"]), float(row["df2"]), alpha)


def compare_means(
    means: pd.DataFrame, factors: Sequence[str], ms_error: float, df_error: float, alpha: float = 0.05
) -> NewmanKeuls:
    """Newman-Keuls on given means, their ``n`` and an error term.

    Parameters
    ----------
    means : DataFrame
        Columns ``factors``, ``mean`` and ``n`` (values averaged into each mean).
    factors : sequence of str
        Columns naming a mean's levels.
    ms_error, df_error : float
        Error mean square and its degrees of freedom.
    alpha : float
        Level of the stepwise decision.

    Examples
    --------
    Lane's HyperStat example (five groups of 5, MSE = 30, df = 20):

    >>> m = pd.DataFrame({"g": list("abcde"), "mean": [10, 11, 14, 18, 25], "n": 5})
    >>> r = compare_means(m, ["g"], 30.0, 20)
    >>> [[r.levels(i)["g"] for i in s] for s in r.homogeneous_subsets()]
    [['a', 'b', 'c', 'd'], ['d', 'e']]
    """
    factors = list(factors)
    if len(means) < 2:
        raise ToonfaceError(f"effect {':'.join(factors)!r} has one mean only")
    if not (ms_error > 0 and df_error > 0):
        raise ToonfaceError(f"error term MS = {ms_error}, df = {df_error}: cannot compare means")
    ms, df = float(ms_error), float(df_error)
    means = means.sort_values("mean", kind="stable").reset_index(drop=True)
    means["rank"] = np.arange(1, len(means) + 1)
    m = means["mean"].to_numpy(dtype=float)
    n = means["n"].to_numpy(dtype=float)
    i, j = np.triu_indices(len(m), k=1)  # i lower, j higher in the ordering
    lo, hi = m[i], m[j]
    # the step counts every mean inside the pair's range, ties at either end included
    tol = 1e-12 * max(1.0, float(np.abs(m).max()))
    step = np.array([int(np.sum((m >= a - tol) & (m <= b + tol))) for a, b in zip(lo, hi, strict=True)])
    step = np.maximum(step, 2)
    diff = m[j] - m[i]
    se = np.sqrt(ms / 2 * (1 / n[i] + 1 / n[j]))
    q = np.abs(diff) / se
    p = np.empty(len(q))
    for s in np.unique(step):
        sel = step == s
        p[sel] = studentized_range_sf(q[sel], int(s), df)
    pairs = pd.DataFrame({"a": j, "b": i, "diff": diff, "se": se, "q": q, "step": step, "df": df, "p": p})
    pairs["significant"] = _stepwise(pairs, len(m), alpha)
    pairs = pairs.sort_values(["step", "a", "b"], ascending=[False, False, True]).reset_index(drop=True)
    return NewmanKeuls(
        effect=":".join(factors),
        factors=factors,
        error_ms=ms,
        error_df=df,
        means=means,
        pairs=pairs,
        alpha=alpha,
    )


def _stepwise(pairs: pd.DataFrame, k: int, alpha: float) -> np.ndarray:
    """Newman-Keuls decisions: a pair differs only if its q exceeds the critical value
    for its step and every range that contains it also differs (Keuls 1952)."""
    sig = np.zeros(len(pairs), dtype=bool)
    lookup = {(int(r.b), int(r.a)): n for n, r in enumerate(pairs.itertuples())}
    # widest ranges first; a range is tested only if all ranges containing it differ
    for width in range(k - 1, 0, -1):
        for lo in range(0, k - width):
            hi = lo + width
            idx = lookup[(lo, hi)]
            outer = [(a, b) for a, b in ((lo - 1, hi), (lo, hi + 1)) if 0 <= a and b < k]
            if any(not sig[lookup[o]] for o in outer):
                continue
            # p < alpha is q > the critical value of the pair's step (the tail is monotone)
            sig[idx] = pairs.at[idx, "p"] < alpha
    return sig


def newman_keuls(
    data: pd.DataFrame,
    dv: str,
    subject: str,
    within: Sequence[str] = (),
    between: Sequence[str] = (),
    effect: str = "",
    alpha: float = 0.05,
    ss_type: Literal[2, 3] = 3,
    levels: dict[str, Sequence] | None = None,
    source: str = "data",
) -> NewmanKeuls:
    """Newman-Keuls post hoc comparisons of the means of one effect.

    Parameters
    ----------
    data, dv, subject, within, between, ss_type, levels, source
        As for :func:`analysis.mixed_anova`.
    effect : str
        Main effect or interaction, factors joined by ':' (``"condition:emotion"``).
    alpha : float
        Level of the stepwise decision.

    Returns
    -------
    NewmanKeuls

    Notes
    -----
    Means are ordered; for the pair (i, j) ``q = |m_i - m_j| / se`` with
    ``se = sqrt(MS_error / 2 * (1/n_i + 1/n_j))`` and the step is the number
    of means its range spans; ``p = P(Q(step, df_error) > q)``.  A pair is
    declared different only if every wider range containing it is.

    References
    ----------
    Newman, D. (1939). The distribution of the range in samples from a normal
    population, expressed in terms of an independent estimate of standard
    deviation. *Biometrika* 31, 20-30.
    Keuls, M. (1952). The use of the "studentized range" in connection with an
    analysis of variance. *Euphytica* 1, 112-122.
    """
    if not effect:
        raise ToonfaceError("name the effect to compare, e.g. 'condition' or 'condition:emotion'")
    factors = effect.split(":")
    unknown = [f for f in factors if f not in list(within) + list(between)]
    if unknown:
        raise ToonfaceError(f"effect {effect!r}: {unknown} not among the design's factors")
    cells = cell_means(data, dv, subject, within, between, levels=levels, source=source)
    fit = fit_mixed_anova(cells, ss_type=ss_type)
    return newman_keuls_fit(fit, effect, alpha=alpha)
