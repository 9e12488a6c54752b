"""From long-format answers to one row of cell means per participant.

The paper "averaged the data over the two examples and the three
repetitions" before the ANOVA; :func:`cell_means` does exactly that, for any
crossing of within-subject factors, and drops a participant who lacks a cell
(with a warning naming them, as afex does) rather than inventing data.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from common.errors import ToonfaceError


class AnalysisWarning(UserWarning):
    """Something was left out of an analysis (a participant, rows with NaNs)."""


@dataclass
class CellMeans:
    """Participants x within cells, the input every statistic here works on.

    Attributes
    ----------
    y : ndarray, shape (n_subjects, n_cells)
        Mean of the dependent variable per participant and within cell; cells
        in ``itertools.product`` order of ``within_levels`` (first factor slowest).
    subjects : list of str
        Participant ids, row order of ``y``.
    between : DataFrame
        One row per participant (index ``subjects``), one column per between factor.
    within_levels, between_levels : dict
        Levels of each factor, in analysis order.
    n_obs : ndarray
        Number of raw rows averaged into each cell mean.
    dropped : list of str
        Participants left out because a cell was empty.
    """

    y: np.ndarray
    subjects: list[str]
    between: pd.DataFrame
    within_levels: dict[str, list]
    between_levels: dict[str, list]
    n_obs: np.ndarray
    dropped: list[str] = field(default_factory=list)
    dv: str = "rating"

    @property
    def within(self) -> list[str]:
        return list(self.within_levels)

    @property
    def between_factors(self) -> list[str]:
        return list(self.between_levels)

    def cells(self) -> list[tuple]:
        """Within cells in the column order of ``y``."""
        return list(itertools.product(*self.within_levels.values()))


def _levels(values: pd.Series, given: Sequence | None, name: str, source: str) -> list:
    present = list(pd.unique(values))
    if given is not None:
        given = list(given)
        missing = [lv for lv in given if lv not in present]
        if missing:
            raise ToonfaceError(f"factor {name!r}: level(s) {missing} have no data for anyone", path=source)
        extra = [lv for lv in present if lv not in given]
        if extra:
            raise ToonfaceError(
                f"factor {name!r}: unexpected level(s) {extra} (expected {given})", path=source
            )
        return given
    if isinstance(values.dtype, pd.CategoricalDtype):
        return [lv for lv in values.cat.categories if lv in present]
    try:
        return sorted(present)
    except TypeError:
        return present


def cell_means(
    data: pd.DataFrame,
    dv: str,
    subject: str,
    within: Sequence[str] = (),
    between: Sequence[str] = (),
    levels: dict[str, Sequence] | None = None,
    source: str = "data",
) -> CellMeans:
    """Average repetitions per participant and within cell.

    Parameters
    ----------
    data : DataFrame
        Long format, one row per answer.
    dv, subject : str
        Dependent-variable and participant columns.
    within, between : sequence of str
        Within- and between-subject factor columns.
    levels : dict, optional
        Expected levels per factor (and their order); a level nobody has is an error.
    source : str
        Name of the data (a file name) for error messages.

    Returns
    -------
    CellMeans

    Raises
    ------
    ToonfaceError
        Missing columns, NaNs in a factor, a factor with one level, a
        participant in two between groups, nobody left after dropping.
    """
    within, between = list(within), list(between)
    levels = dict(levels or {})
    names = [dv, subject, *within, *between]
    missing = [c for c in dict.fromkeys(names) if c not in data.columns]
    if missing:
        raise ToonfaceError(f"no column(s) {missing} (columns are {list(data.columns)})", path=source)
    dup = [c for c in within + between if (within + between).count(c) > 1 or c in (dv, subject)]
    if dup:
        raise ToonfaceError(f"column(s) {sorted(set(dup))} named twice in the design", path=source)
    df = data[names].copy()
    for col in [subject, *within, *between]:
        bad = df[col].isna()
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0]) + 2
            raise ToonfaceError(f"column {col!r} is empty on line {row}", path=source)
    y = pd.to_numeric(df[dv], errors="coerce")
    if (y.isna() & df[dv].notna()).any():
        row = int(np.flatnonzero((y.isna() & df[dv].notna()).to_numpy())[0]) + 2
        raise ToonfaceError(
            f"column {dv!r} is not a number on line {row}: {df[dv].iloc[row - 2]!r}", path=source
        )
    df[dv] = y
    nan = df[dv].isna() | ~np.isfinite(df[dv].to_numpy(dtype=float, na_value=np.nan))
    if nan.any():
        who = sorted(map(str, df.loc[nan, subject].unique()))
        warnings.warn(
            f"{source}: {int(nan.sum())} row(s) with no value of {dv!r} left out (participants {who})",
            AnalysisWarning,
            stacklevel=2,
        )
        df = df.loc[~nan]
    df[subject] = df[subject].astype(str)

    within_levels = {f: _levels(df[f], levels.get(f), f, source) for f in within}
    between_levels = {f: _levels(df[f], levels.get(f), f, source) for f in between}
    for f, lv in {**within_levels, **between_levels}.items():
        if len(lv) < 2:
            raise ToonfaceError(
                f"factor {f!r} has only one level {lv}; leave it out of the design", path=source
            )

    groups = df.groupby(subject, sort=False)
    subjects_all = list(pd.unique(df[subject]))
    if between:
        nb = groups[between].nunique()
        two = nb[(nb > 1).any(axis=1)]
        if len(two):
            s = two.index[0]
            f = next(c for c in between if two.loc[s, c] > 1)
            vals = sorted(map(str, df.loc[df[subject] == s, f].unique()))
            raise ToonfaceError(f"participant {s!r} is in two {f!r} groups {vals}", path=source)
        btab = groups[between].first()
    else:
        btab = pd.DataFrame(index=pd.Index(subjects_all, name=subject))

    # one pass of bincount over (participant, cell) codes: linear in the number of answers
    subj_code = pd.Categorical(df[subject], categories=subjects_all).codes.astype(np.int64)
    cell_code = np.zeros(len(df), dtype=np.int64)
    n_cells = 1
    for f, lv in within_levels.items():
        cell_code = cell_code * len(lv) + pd.Categorical(df[f], categories=lv).codes
        n_cells *= len(lv)
    flat = subj_code * n_cells + cell_code
    size = len(subjects_all) * n_cells
    counts = np.bincount(flat, minlength=size).reshape(len(subjects_all), n_cells)
    sums = np.bincount(flat, weights=df[dv].to_numpy(dtype=float), minlength=size)
    with np.errstate(invalid="ignore", divide="ignore"):
        means = np.where(counts > 0, sums.reshape(counts.shape) / np.maximum(counts, 1), np.nan)
    empty = np.isnan(means).any(axis=1)
    dropped = [s for s, e in zip(subjects_all, empty, strict=True) if e]
    if dropped:
        warnings.warn(
            f"{source}: participant(s) {dropped} left out: they have no data in some cell of {within}",
            AnalysisWarning,
            stacklevel=2,
        )
    keep = ~empty
    subjects = [s for s, k in zip(subjects_all, keep, strict=True) if k]
    btab = btab.loc[subjects]
    if not subjects:
        cells = list(itertools.product(*within_levels.values()))
        have = (~np.isnan(means)).sum(axis=0)
        worst = [dict(zip(within, cells[i], strict=True)) for i in np.argsort(have)[:3]]
        raise ToonfaceError(
            f"no participant has data in every cell of {within}; emptiest cells {worst} "
            "(filter the rows, e.g. --where experiment=unrefined)",
            path=source,
        )
    for f, lv in between_levels.items():
        left = [x for x in lv if x in set(btab[f])]
        if len(left) < 2:
            raise ToonfaceError(
                f"between factor {f!r} has only level(s) {left} after dropping participants {dropped}",
                path=source,
            )
        between_levels[f] = left
    _check_error_term(data, subject, subjects, btab, dropped, source)
    return CellMeans(
        y=means[keep].astype(float),
        subjects=subjects,
        between=btab,
        within_levels=within_levels,
        between_levels=between_levels,
        n_obs=counts[keep],
        dropped=dropped,
        dv=dv,
    )


def _check_error_term(
    data: pd.DataFrame,
    subject: str,
    subjects: list[str],
    btab: pd.DataFrame,
    dropped: list[str],
    source: str,
) -> None:
    """Raise if the participants left cannot estimate an error term (no more of them than groups).

    The message names every participant left and the file(s) their rows come
    from (the ``source_file`` column :func:`analysis.responses.load_responses`
    adds), else ``source``.  Tested in ``tests/test_analysis_errors.py``.
    """
    groups = len(btab.drop_duplicates()) if len(btab.columns) else 1
    if len(subjects) > groups:
        return
    if "source_file" in data.columns:
        files = data.groupby(data[subject].astype(str), sort=False)["source_file"].unique()
        who = [f"{s} ({' and '.join(map(str, files.get(s, [source])))})" for s in subjects]
    else:
        who = [f"{s} ({source})" for s in subjects]
    left_out = f"; left out for missing cells: {', '.join(dropped)}" if dropped else ""
    raise ToonfaceError(
        f"{len(subjects)} participant(s) cannot estimate an error term: {', '.join(who)}; "
        f"the model has {groups} group(s) of participants and needs more participants than groups"
        f"{left_out} (add participants or leave between factors out)",
        path=source,
    )
