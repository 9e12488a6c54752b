"""Newman-Keuls against a loop-based reference, textbook examples, and R's ptukey."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from scipy.interpolate import CubicSpline

from analysis import compare_means, newman_keuls, studentized_range_isf, studentized_range_sf
from tests.fixed_means import simulate_responses
from tests.naive.newman_keuls import naive_newman_keuls

R_DIR = Path(__file__).resolve().parent / "r"


def test_studentized_range_matches_scipy_exactly():
    rng = np.random.default_rng(0)
    for _ in range(12):
        q, k, df = (
            rng.uniform(0.2, 8),
            int(rng.choice([2, 3, 5, 10, 14])),
            float(rng.choice([2, 5, 16, 72, 900])),
        )
        assert studentized_range_sf(np.array([q]), k, df)[0] == pytest.approx(
            stats.studentized_range.sf(q, k, df), abs=1e-9
        )


def test_studentized_range_matches_r_ptukey_to_its_accuracy():
    # R's ptukey is documented as accurate to about 1e-6 (?ptukey, Copenhaver & Holland 1988)
    for r in json.loads((R_DIR / "reference" / "ptukey.json").read_text()):
        ours = studentized_range_sf(np.array([r["q"]]), r["nmeans"], r["df"])[0]
        assert ours == pytest.approx(r["p"], abs=2e-6)


def test_shared_tables_equal_each_k_computed_alone():
    """The spline of every k takes Phi(z) - Phi(z - w) from blocks shared by all k; its values
    are those of the direct computation on k's own grid in blocks of 2000 w, bit for bit."""
    from analysis import _ptukey

    for k in (2, 3, 7, 14, 30, 90):
        w = np.arange(0.0, _ptukey._w_max(k) + _ptukey._W_STEP / 2, _ptukey._W_STEP)
        direct = np.concatenate([_ptukey._range_sf(w[i : i + 2000], k) for i in range(0, w.size, 2000)])
        spline = _ptukey._range_sf_spline(k)
        alone = CubicSpline(w, direct)
        assert np.array_equal(spline.x, alone.x) and np.array_equal(spline.c, alone.c)


def test_lane_hyperstat_example():
    # Lane, D. M., HyperStat Online Statistics Textbook, "All Pairwise Comparisons among Means:
    # Newman-Keuls Procedure" (2 of 4): means 10, 11, 14, 18, 25, n = 5, MSE = 30, df = 20;
    # critical values 2.95, 3.58, 3.96, 4.23 for spans 2-5; 10 vs 25 gives 6.12, significant.
    assert [round(studentized_range_isf(0.05, s, 20), 2) for s in (2, 3, 4, 5)] == [2.95, 3.58, 3.96, 4.23]
    m = pd.DataFrame({"g": list("abcde"), "mean": [10.0, 11, 14, 18, 25], "n": 5})
    r = compare_means(m, ["g"], 30.0, 20)
    top = r.pairs.iloc[0]
    assert (top.a, top.b, top.step, round(top.q, 2), top.significant) == (4, 0, 5, 6.12, True)
    # continuing the book's procedure by hand: 25 differs from 10, 11, 14; 18 vs 10 (q = 3.27 < 3.96)
    # is not significant, so 10-18 is one subset; 25 vs 18 (2.86 < 2.95) is not significant
    assert r.homogeneous_subsets() == [[0, 1, 2, 3], [3, 4]]


def test_welsch_critical_values():
    # Welsch (1977), "A modification of the Newman-Keuls procedure for multiple comparisons",
    # MIT Sloan WP, example with df = 30: N-K test values 4.30, 4.10, 3.85, 3.49, 2.89 for k = 6..2
    got = [round(studentized_range_isf(0.05, k, 30), 2) for k in (6, 5, 4, 3, 2)]
    assert got == [4.30, 4.10, 3.85, 3.49, 2.89]


@pytest.mark.parametrize("seed", [3, 5])
def test_matches_the_loop_based_reference(seed):
    rng = np.random.default_rng(seed)
    k = 6
    means = list(np.round(rng.normal(4, 1, k), 1))  # rounding makes ties likely
    ns = list(rng.integers(5, 12, k))
    ms, df = float(rng.uniform(0.3, 2)), float(rng.integers(10, 80))
    ref = naive_newman_keuls(means, ns, ms, df)
    r = compare_means(pd.DataFrame({"g": range(k), "mean": means, "n": ns}), ["g"], ms, df)
    lab = r.means["g"].to_numpy()
    assert len(r.pairs) == len(ref)
    for p in r.pairs.itertuples():
        a, b = int(lab[p.a]), int(lab[p.b])
        q, step, pv, sig = ref[(a, b)] if (a, b) in ref else ref[(b, a)]
        assert p.step == step
        assert p.q == pytest.approx(q, rel=1e-12)
        assert p.p == pytest.approx(pv, abs=1e-9)
        assert bool(p.significant) == bool(sig)


def test_repeated_measures_error_term_and_means():
    d = simulate_responses(seed=5)
    d = d[d.question == "expressive"]
    r = newman_keuls(d, "rating", "participant", ["condition", "emotion"], ["sex"], effect="condition")
    from analysis import mixed_anova

    t = mixed_anova(d, "rating", "participant", ["condition", "emotion"], ["sex"]).set_index("effect")
    assert r.error_ms == t.loc["condition", "ms_error"] and r.error_df == 64
    # a mean is the average over participants of their means over emotions, examples, repetitions
    per = (
        d.groupby(["participant", "condition", "emotion"]).rating.mean().groupby(["participant", "condition"])
    )
    expect = per.mean().groupby("condition").mean()
    for row in r.means.itertuples():
        assert row.mean == pytest.approx(expect[row.condition], rel=1e-12) and row.n == 18 * 2
    mixed = newman_keuls(
        d, "rating", "participant", ["condition", "emotion"], ["sex"], effect="sex:condition"
    )
    assert set(mixed.means.n) == {7 * 2, 11 * 2}
    assert mixed.error_ms == t.loc["sex:condition", "ms_error"]
    js = mixed.to_dict()
    assert js["error"] == {"ms": mixed.error_ms, "df": 64.0} and len(js["pairs"]) == 45


def test_two_means_reproduce_the_anova_f_test():
    # for two levels the studentized range test is the F test: q^2 / 2 = F and the same p
    # (with equal groups: with unequal ones type 3 tests unweighted means, post hoc the observed ones)
    d = simulate_responses(n_female=9, n_male=9, seed=6)
    d = d[d.question == "message"]
    from analysis import mixed_anova

    t = mixed_anova(d, "rating", "participant", ["condition", "emotion"], ["sex"]).set_index("effect")
    for effect in ("emotion", "sex"):
        r = newman_keuls(d, "rating", "participant", ["condition", "emotion"], ["sex"], effect=effect)
        pair = r.pairs.iloc[0]
        assert pair.q**2 / 2 == pytest.approx(t.loc[effect, "F"], rel=1e-10)
        assert pair.p == pytest.approx(t.loc[effect, "p"], rel=1e-6, abs=1e-12)


def test_docstring_examples_run():
    import doctest

    import analysis._anova
    import analysis._posthoc

    for mod in (analysis._anova, analysis._posthoc):
        res = doctest.testmod(mod, verbose=False)
        assert res.attempted > 0 and res.failed == 0, mod.__name__
