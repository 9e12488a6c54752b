"""analysis.power_anova: the batch ANOVA gives mixed_anova's F, df, p and GG correction, study by study."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from analysis import mixed_anova
from analysis.power_anova import batch_mixed_anova, effect_names


def _long(y: np.ndarray, within: dict[str, int], codes: np.ndarray | None) -> pd.DataFrame:
    rows = []
    cells = list(itertools.product(*[range(k) for k in within.values()]))
    for i in range(y.shape[0]):
        for j, cell in enumerate(cells):
            row = {"participant": f"p{i:02d}", "y": y[i, j]}
            row |= {f: f"{f}{lv}" for f, lv in zip(within, cell, strict=True)}
            if codes is not None:
                row["g"] = f"g{codes[i]}"
            rows.append(row)
    return pd.DataFrame(rows)


@pytest.mark.parametrize(
    ("within", "groups", "n"),
    [
        ({"a": 5, "b": 2}, [7, 11], 18),
        ({"a": 4}, None, 12),
        ({"a": 3, "b": 3}, [3, 4, 5], 12),
        ({"b": 2}, [4, 6], 10),
    ],
)
def test_batch_anova_matches_the_project_anova_on_random_data(within, groups, n):
    rng = np.random.default_rng(sum(within.values()) + n)
    cells = int(np.prod(list(within.values())))
    # unequal variances and correlations, so sphericity fails and GG matters
    mix = rng.standard_normal((cells, cells)) * rng.uniform(0.2, 2.0, cells)
    y = rng.standard_normal((3, n, 1)) + rng.standard_normal((3, n, cells)) @ mix + rng.normal(0, 1, cells)
    codes = None if groups is None else np.repeat(np.arange(len(groups)), groups)
    fits = batch_mixed_anova(y, within, None if codes is None else ("g", codes))
    assert set(fits) == set(effect_names(list(within), None if codes is None else "g"))
    for s in range(3):
        ref = mixed_anova(
            _long(y[s], within, codes), "y", "participant", list(within), [] if codes is None else ["g"]
        )
        assert len(ref) == len(fits)
        for _, r in ref.iterrows():
            got = fits[r["effect"]]
            assert got.df1 == r["df1"] and got.df2 == r["df2"]
            np.testing.assert_allclose(got.F[s], r["F"], rtol=1e-9)
            np.testing.assert_allclose(got.p[s], r["p"], rtol=1e-8, atol=1e-300)
            if np.isnan(r["eps_gg"]):
                assert np.isnan(got.eps_gg[s])
            else:
                np.testing.assert_allclose(got.eps_gg[s], r["eps_gg"], rtol=1e-9)
                np.testing.assert_allclose(got.p_gg[s], r["p_gg"], rtol=1e-8, atol=1e-300)
