"""Loop-based split-plot ANOVA sums of squares for balanced designs.

Obviously correct and slow: every sum of squares is a sum over observations
of squared effect estimates built from marginal means by inclusion-exclusion
(Winer, Brown & Michels 1991, ch. 7; Maxwell & Delaney 2004, ch. 14).
Participants are nested in the between cells; each participant has one value
per within cell.  Balanced means equal group sizes, where types 2 and 3 agree.
"""

from __future__ import annotations

import itertools

from scipy import stats


def _mean(obs, keys, key_of):
    sums, counts = {}, {}
    for o in obs:
        k = tuple(key_of(o, f) for f in keys)
        sums[k] = sums.get(k, 0.0) + o["y"]
        counts[k] = counts.get(k, 0) + 1
    return {k: sums[k] / counts[k] for k in sums}


def _effect(obs, factors, key_of, base=()):
    """Sum over observations of the squared inclusion-exclusion effect of ``factors``."""
    tables = {}
    for r in range(len(factors) + 1):
        for sub in itertools.combinations(factors, r):
            tables[sub] = _mean(obs, (*base, *sub), key_of)
    total = 0.0
    for o in obs:
        e = 0.0
        for sub, tab in tables.items():
            sign = (-1) ** (len(factors) - len(sub))
            e += sign * tab[tuple(key_of(o, f) for f in (*base, *sub))]
        total += e * e
    return total


def naive_split_plot(rows, within, between):
    """rows: dicts with 'subject', factor levels and 'y' (one per subject and within cell).

    Returns {effect name: (SS, df1, SS_error, df2, F, p)} with effect names
    between factors first, as afex prints them.
    """

    def key_of(o, f):
        return o[f]

    subjects = sorted({o["subject"] for o in rows})
    groups = {tuple(o[f] for f in between) for o in rows}
    n_levels = {f: len({o[f] for o in rows}) for f in within + between}
    out = {}
    for wr in range(len(within) + 1):
        for w in itertools.combinations(within, wr):
            # error of this stratum: participants (within groups) x w
            if between:
                # subject x w within groups = effect(subject, w) restricted; subject is nested in
                # the groups, so (subject x w) - sum over between subsets b of (b x w) effects
                err = _effect(rows, ("subject", *w), key_of)
                for br in range(1, len(between) + 1):
                    for b in itertools.combinations(between, br):
                        err -= _effect(rows, (*b, *w), key_of)
            else:
                err = _effect(rows, ("subject", *w), key_of)
            dfw = 1
            for f in w:
                dfw *= n_levels[f] - 1
            df2 = (len(subjects) - len(groups)) * dfw
            for br in range(len(between) + 1):
                for b in itertools.combinations(between, br):
                    if not b and not w:
                        continue
                    ss = _effect(rows, (*b, *w), key_of)
                    df1 = dfw
                    for f in b:
                        df1 *= n_levels[f] - 1
                    f_val = (ss / df1) / (err / df2)
                    out[":".join((*b, *w))] = (ss, df1, err, df2, f_val, stats.f.sf(f_val, df1, df2))
    return out
