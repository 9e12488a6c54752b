"""mixed_anova against R (afex type 3/2, car), published numbers, a loop-based naive ANOVA and pingouin."""

from __future__ import annotations

import json
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis import AnalysisWarning, mixed_anova
from common.errors import ToonfaceError
from tests.naive.anova import naive_split_plot

R_DIR = Path(__file__).resolve().parent / "r"
DESIGNS = json.loads((R_DIR / "designs.json").read_text())
FIELDS = ("df1", "df2", "ss", "ss_error", "ms_error", "F", "p", "pes", "ges")
FIELDS += ("eps_gg", "p_gg", "eps_hf", "p_hf", "mauchly_w", "mauchly_p")


def _ours(design: dict, ss_type: int) -> pd.DataFrame:
    data = pd.read_csv(R_DIR / "data" / design["file"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AnalysisWarning)
        return mixed_anova(
            data,
            design["dv"],
            design["id"],
            design["within"],
            design["between"],
            ss_type=ss_type,
            observed=design["observed"],
        )


def _compare(ours: pd.DataFrame, ref: dict, fields=FIELDS, rtol=1e-8) -> None:
    assert list(ours["effect"]) == [e["effect"] for e in ref["effects"]]
    for e in ref["effects"]:
        row = ours.loc[ours.effect == e["effect"]].iloc[0]
        for k in fields:
            if k not in e:
                continue
            if e[k] is None:
                assert np.isnan(row[k]), (e["effect"], k)
            else:
                assert row[k] == pytest.approx(e[k], rel=rtol, abs=1e-300), (e["effect"], k, row[k], e[k])


@pytest.mark.parametrize("ss_type", [3, 2])
@pytest.mark.parametrize("design", DESIGNS, ids=[d["name"] for d in DESIGNS])
def test_matches_committed_afex_reference(design, ss_type):
    ref = json.loads((R_DIR / "reference" / f"{design['name']}_type{ss_type}.json").read_text())
    ours = _ours(design, ss_type)
    _compare(ours, ref)
    assert ours.attrs["dropped_participants"] == ref["dropped_participants"]


def test_empty_cell_participant_is_dropped_with_a_warning():
    design = next(d for d in DESIGNS if d["name"] == "paper_empty_cell")
    data = pd.read_csv(R_DIR / "data" / design["file"])
    with pytest.warns(AnalysisWarning, match="P05"):
        t = mixed_anova(data, "rating", "participant", ["condition", "emotion"], ["sex"])
    assert t.attrs["dropped_participants"] == ["P05"]
    assert t.loc[t.effect == "condition", "df2"].item() == 4 * 15


def test_sphericity_design_is_really_violated():
    design = next(d for d in DESIGNS if d["name"] == "sphericity_violated")
    t = _ours(design, 3)
    assert t.loc[t.effect == "time", "mauchly_p"].item() < 0.01
    assert t.loc[t.effect == "time", "eps_gg"].item() < 0.6


def test_obrien_kaiser_matches_car_on_the_multivariate_lm():
    ref = json.loads((R_DIR / "reference" / "OBrienKaiser_car_type3.json").read_text())
    wide = pd.read_csv(R_DIR / "data" / "OBrienKaiser_wide.csv")
    long = wide.melt(id_vars=["id", "treatment", "gender"], var_name="cell", value_name="value")
    long["phase"] = long["cell"].str.split(".").str[0]
    long["hour"] = long["cell"].str.split(".").str[1]
    ours = mixed_anova(long, "value", "id", ["phase", "hour"], ["treatment", "gender"])
    ref_effects = {e["effect"]: e for e in ref["effects"]}
    # car names between x within effects the same way afex does
    assert set(ours.effect) == set(ref_effects)
    for e, r in ref_effects.items():
        row = ours.loc[ours.effect == e].iloc[0]
        for k in ("df1", "df2", "ss", "ss_error", "F", "p", "eps_gg", "eps_hf", "mauchly_w", "mauchly_p"):
            if r[k] is None:
                assert np.isnan(row[k])
            else:
                assert row[k] == pytest.approx(r[k], rel=1e-8), (e, k)


def test_obrien_kaiser_numbers_published_in_afex_documentation():
    # afex ?aov_car example output (afex 1.x, rdrr.io/github/singmann/afex/src/examples/examples.aov_car.R):
    # treatment 2, 10 F 3.94 ges .198; gender 1, 10 3.66 .115; treatment:gender 2.86 .179;
    # phase 1.60, 15.99 MSE 5.02 F 16.13 ges .151? (printed .15); hour 1.84, 18.41 MSE 3.39 F 16.69
    design = next(d for d in DESIGNS if d["name"] == "obk")
    t = _ours(design, 3).set_index("effect")
    assert round(t.loc["treatment", "F"], 2) == 3.94 and round(t.loc["treatment", "ges"], 3) == 0.198
    assert round(t.loc["gender", "F"], 2) == 3.66 and round(t.loc["gender", "ges"], 3) == 0.115
    assert (
        round(t.loc["treatment:gender", "F"], 2) == 2.86
        and round(t.loc["treatment:gender", "ges"], 3) == 0.179
    )
    assert round(t.loc["treatment", "ms_error"], 2) == 22.81
    ph = t.loc["phase"]
    assert round(ph["F"], 2) == 16.13 and round(ph["ges"], 2) == 0.15
    assert (round(ph["eps_gg"] * ph["df1"], 2), round(ph["eps_gg"] * ph["df2"], 2)) == (1.60, 15.99)
    assert round(ph["ms_error"] / ph["eps_gg"], 2) == 5.02
    assert round(t.loc["treatment:phase", "F"], 2) == 4.85
    hr = t.loc["hour"]
    assert round(hr["F"], 2) == 16.69
    assert (round(hr["eps_gg"] * hr["df1"], 2), round(hr["eps_gg"] * hr["df2"], 2)) == (1.84, 18.41)


def test_maxwell_delaney_table_12_6():
    # Maxwell & Delaney (2004), Designing Experiments and Analyzing Data, 2nd ed., Table 12.6, p. 578
    design = next(d for d in DESIGNS if d["name"] == "md_12_1")
    t = _ours(design, 3).set_index("effect")
    assert t.loc[["angle", "noise", "angle:noise"], "F"].round(2).tolist() == [40.72, 33.77, 45.31]
    assert t.loc[["angle", "noise", "angle:noise"], "ss"].round(6).tolist() == [289920, 285660, 105120]
    assert t.loc[["angle", "noise", "angle:noise"], "ss_error"].round(6).tolist() == [64080, 76140, 20880]
    assert t.loc[["angle", "noise", "angle:noise"], "df2"].tolist() == [18, 9, 18]


@pytest.mark.parametrize("seed", [1, 2])
def test_balanced_designs_match_the_loop_based_anova(seed):
    rng = np.random.default_rng(seed)
    rows = []
    for g1 in ("a", "b"):
        for g2 in ("u", "v", "w"):
            for s in range(3):
                off = rng.normal()
                for w1 in ("x", "y", "z"):
                    for w2 in ("p", "q"):
                        rows.append(
                            {
                                "subject": f"{g1}{g2}{s}",
                                "g1": g1,
                                "g2": g2,
                                "w1": w1,
                                "w2": w2,
                                "y": off + rng.normal() + (w1 == "x") * 0.5,
                            }
                        )
    naive = naive_split_plot(rows, ["w1", "w2"], ["g1", "g2"])
    for ss_type in (3, 2):
        t = mixed_anova(pd.DataFrame(rows), "y", "subject", ["w1", "w2"], ["g1", "g2"], ss_type=ss_type)
        assert set(t.effect) == set(naive)
        for r in t.itertuples():
            ss, df1, err, df2, f_val, p = naive[r.effect]
            assert (r.df1, r.df2) == (df1, df2)
            assert r.ss == pytest.approx(ss, rel=1e-10)
            assert r.ss_error == pytest.approx(err, rel=1e-10)
            assert r.F == pytest.approx(f_val, rel=1e-10)
            assert r.p == pytest.approx(p, rel=1e-8)


@pytest.mark.filterwarnings("ignore:Epsilon values might be")
def test_pingouin_agrees_where_it_fits():
    pg = pytest.importorskip("pingouin")
    design = next(d for d in DESIGNS if d["name"] == "one_within_one_between")
    data = pd.read_csv(R_DIR / "data" / design["file"])
    # pingouin weights unequal groups (sequential SS), which is type 2 here
    ours = mixed_anova(data, "y", "id", ["t"], ["g"], ss_type=2).set_index("effect")
    theirs = pg.mixed_anova(data=data, dv="y", within="t", subject="id", between="g").set_index("Source")
    for src, eff in (("g", "g"), ("t", "t"), ("Interaction", "g:t")):
        assert ours.loc[eff, "F"] == pytest.approx(theirs.loc[src, "F"], rel=1e-8)
        assert ours.loc[eff, "ss"] == pytest.approx(theirs.loc[src, "SS"], rel=1e-8)
    design = next(d for d in DESIGNS if d["name"] == "within_only")
    data = pd.read_csv(R_DIR / "data" / design["file"])
    ours = mixed_anova(data, "y", "id", ["a", "b"]).set_index("effect")
    theirs = pg.rm_anova(data=data, dv="y", within=["a", "b"], subject="id").set_index("Source")
    for src, eff in (("a", "a"), ("b", "b"), ("a * b", "a:b")):
        assert ours.loc[eff, "F"] == pytest.approx(theirs.loc[src, "F"], rel=1e-8)


def test_hf_1976_form_differs_only_by_the_group_count():
    design = next(d for d in DESIGNS if d["name"] == "obk")
    data = pd.read_csv(R_DIR / "data" / design["file"])
    a = mixed_anova(data, "value", "id", ["phase", "hour"], ["treatment", "gender"], hf_form="1976")
    gg, k = a.loc[a.effect == "hour", "eps_gg"].item(), 4
    n, groups = 16, 6
    assert a.loc[a.effect == "hour", "eps_hf"].item() == pytest.approx(
        (n * k * gg - 2) / (k * (n - groups - k * gg)), rel=1e-12
    )


@pytest.fixture
def paper_rows():
    design = next(d for d in DESIGNS if d["name"] == "paper_unbalanced")
    return pd.read_csv(R_DIR / "data" / design["file"])


def test_bad_input_is_a_project_error(paper_rows):
    d = paper_rows
    with pytest.raises(ToonfaceError, match="no column"):
        mixed_anova(d, "score", "participant", ["condition"], ["sex"])
    with pytest.raises(ToonfaceError, match="only one level"):
        mixed_anova(d[d.emotion == "anger"], "rating", "participant", ["condition", "emotion"], ["sex"])
    two = d.copy()
    two.loc[two.index[:3], "sex"] = "male" if two["sex"].iloc[0] == "female" else "female"
    with pytest.raises(ToonfaceError, match="two 'sex' groups"):
        mixed_anova(two, "rating", "participant", ["condition", "emotion"], ["sex"])
    with pytest.raises(ToonfaceError, match="no data for anyone"):
        mixed_anova(
            d[d.condition != "sax"],
            "rating",
            "participant",
            ["condition", "emotion"],
            ["sex"],
            levels={"condition": ["artist", "mocap", "distance", "sax", "hmm"]},
        )
    gone = d[~((d.condition == "sax") & (d.emotion == "anger"))]
    with pytest.raises(ToonfaceError, match="no participant has data in every cell"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AnalysisWarning)
            mixed_anova(gone, "rating", "participant", ["condition", "emotion"], ["sex"])
    nan = d.copy().astype({"rating": float})
    nan.loc[nan.index[0], "rating"] = np.nan
    with pytest.warns(AnalysisWarning, match="1 row"):
        t = mixed_anova(nan, "rating", "participant", ["condition", "emotion"], ["sex"])
    assert t.attrs["dropped_participants"] == []  # the other repetitions still fill the cell


@pytest.mark.rstats
def test_live_r_reproduces_the_committed_reference(tmp_path):
    if shutil.which("Rscript") is None:
        pytest.skip("Rscript not installed")
    proc = subprocess.run(
        ["Rscript", str(R_DIR / "make_reference.R"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    if proc.returncode != 0 and "there is no package" in proc.stderr:
        pytest.skip("R lacks afex/car")
    assert proc.returncode == 0, proc.stderr
    for design in DESIGNS:
        for ss_type in (3, 2):
            live = json.loads((tmp_path / f"{design['name']}_type{ss_type}.json").read_text())
            _compare(_ours(design, ss_type), live)


def test_split_plot_published_with_sas_proc_glm():
    # L. Winner, STA 6207 (University of Florida), example 15.2 (www.stat.ufl.edu/~winner/sta6207/sas/
    # ex_15_2.lst): 4 treatments x 3 units each, 4 days within; SAS PROC GLM type III output
    y = {
        1: [[0.22, 0.56, 0.66, 0.89], [0.68, 0.91, 1.06, 0.80], [0.68, 0.45, 0.72, 0.89]],
        2: [[2.53, 2.70, 2.10, 1.50], [2.59, 1.43, 1.35, 0.74], [0.56, 1.37, 1.87, 1.21]],
        3: [[0.22, 0.22, 0.20, 0.11], [0.45, 0.28, 1.24, 0.86], [0.22, 0.33, 0.34, 0.20]],
        4: [[0.22, 0.80, 0.80, 0.37], [0.22, 0.62, 0.89, 0.95], [0.22, 0.56, 0.69, 0.63]],
    }
    rows = [
        {"unit": f"{trt}-{u}", "trt": trt, "day": day, "y": v}
        for trt, units in y.items()
        for u, vals in enumerate(units)
        for day, v in zip((2, 4, 6, 8), vals, strict=True)
    ]
    t = mixed_anova(pd.DataFrame(rows), "y", "unit", ["day"], ["trt"]).set_index("effect")
    assert t.loc["trt", "ss"] == pytest.approx(11.56497292, abs=5e-9)
    assert t.loc["trt", "ss_error"] == pytest.approx(2.76513333, abs=5e-9)  # unit(trt)
    assert (round(t.loc["trt", "F"], 2), round(t.loc["trt", "p"], 4)) == (11.15, 0.0031)
    assert t.loc["day", "ss"] == pytest.approx(0.48957292, abs=5e-9)
    assert t.loc["trt:day", "ss"] == pytest.approx(1.54563542, abs=5e-9)
    assert t.loc["day", "ms_error"] == pytest.approx(0.13375278, abs=5e-9) and t.loc["day", "df2"] == 24
    assert (round(t.loc["day", "F"], 2), round(t.loc["day", "p"], 4)) == (1.22, 0.3239)
    assert (round(t.loc["trt:day", "F"], 2), round(t.loc["trt:day", "p"], 4)) == (1.28, 0.2955)
