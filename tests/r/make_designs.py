"""Write the generated designs that tests/r/make_reference.R analyses.

    .venv/bin/python tests/r/make_designs.py

Each design is a long-format CSV in tests/r/data/ plus an entry in
tests/r/designs.json.  The data are random (fixed seeds); the expected
numbers come from R, never from toonface.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pandas as pd

from tests.fixed_means import simulate_responses

HERE = Path(__file__).resolve().parent


def _paper(seed: int, n_female: int, n_male: int, question: str) -> pd.DataFrame:
    d = simulate_responses(n_female=n_female, n_male=n_male, seed=seed)
    d = d[d.question == question]
    return d[["participant", "sex", "condition", "emotion", "example", "repetition", "rating"]]


def _gaussian(seed, within: dict, between: dict, counts, cov_scale=None) -> pd.DataFrame:
    """Normal data with cell effects; ``cov_scale`` makes sphericity fail on purpose."""
    rng = np.random.default_rng(seed)
    cells = list(itertools.product(*within.values()))
    groups = list(itertools.product(*between.values())) if between else [()]
    rows, sid = [], 0
    for g, n in zip(groups, counts, strict=True):
        shift = rng.normal(0, 1, len(cells))
        for _ in range(n):
            sid += 1
            base = rng.normal(0, 1.0)
            if cov_scale is None:
                e = rng.normal(0, 1, len(cells))
            else:  # a random walk with growing steps: variances and correlations far from spherical
                e = np.cumsum(rng.normal(0, 1, len(cells)) * cov_scale)
            y = base + shift + 0.6 * np.arange(len(cells)) % 3 + e
            for c, v in zip(cells, y, strict=True):
                rows.append(
                    {
                        "id": f"s{sid:03d}",
                        **dict(zip(between, g, strict=True)),
                        **dict(zip(within, c, strict=True)),
                        "y": round(float(v), 6),
                    }
                )
    return pd.DataFrame(rows)


def main() -> None:
    (HERE / "data").mkdir(exist_ok=True)
    designs = []

    def add(name, df, dv, id_, within, between, observed=()):
        df.to_csv(HERE / "data" / f"{name}.csv", index=False)
        designs.append(
            {
                "name": name,
                "file": f"{name}.csv",
                "dv": dv,
                "id": id_,
                "within": list(within),
                "between": list(between),
                "observed": list(observed),
            }
        )

    add(
        "paper_unbalanced",
        _paper(11, 7, 11, "cartoony"),
        "rating",
        "participant",
        ["condition", "emotion"],
        ["sex"],
        ["sex"],
    )
    add(
        "paper_balanced",
        _paper(12, 8, 8, "expressive"),
        "rating",
        "participant",
        ["condition", "emotion"],
        ["sex"],
    )
    empty = _paper(13, 7, 11, "appealing")
    empty = empty[~((empty.participant == "P05") & (empty.condition == "sax") & (empty.emotion == "anger"))]
    add("paper_empty_cell", empty, "rating", "participant", ["condition", "emotion"], ["sex"], ["sex"])
    add(
        "sphericity_violated",
        _gaussian(
            14,
            {"time": ["t1", "t2", "t3", "t4", "t5"]},
            {"group": ["a", "b"]},
            [5, 8],
            cov_scale=np.array([0.2, 0.3, 3.0, 0.2, 4.0]),
        ),
        "y",
        "id",
        ["time"],
        ["group"],
    )
    add(
        "three_within_two_between",
        _gaussian(
            15,
            {"f1": ["x", "y", "z"], "f2": ["p", "q"], "f3": ["u", "v"]},
            {"ga": ["a1", "a2"], "gb": ["b1", "b2"]},
            [4, 6, 5, 3],
        ),
        "y",
        "id",
        ["f1", "f2", "f3"],
        ["ga", "gb"],
        ["gb"],
    )
    add(
        "two_within_two_between",
        _gaussian(
            16,
            {"w1": ["a", "b", "c", "d"], "w2": ["m", "n", "o"]},
            {"ga": ["g1", "g2", "g3"], "gb": ["h1", "h2"]},
            [3, 4, 3, 5, 2, 4],
        ),
        "y",
        "id",
        ["w1", "w2"],
        ["ga", "gb"],
    )
    add(
        "within_only",
        _gaussian(17, {"a": ["a1", "a2", "a3"], "b": ["b1", "b2", "b3"]}, {}, [10]),
        "y",
        "id",
        ["a", "b"],
        [],
    )
    add(
        "one_within_one_between",
        _gaussian(18, {"t": ["t1", "t2", "t3", "t4"]}, {"g": ["g1", "g2", "g3"]}, [4, 5, 6]),
        "y",
        "id",
        ["t"],
        ["g"],
    )
    obk = pd.read_csv(HERE / "data" / "obk_long.csv")
    designs.append(
        {
            "name": "obk",
            "file": "obk_long.csv",
            "dv": "value",
            "id": "id",
            "within": ["phase", "hour"],
            "between": ["treatment", "gender"],
            "observed": ["gender"],
        }
    )
    del obk
    designs.append(
        {
            "name": "md_12_1",
            "file": "md_12.1.csv",
            "dv": "rt",
            "id": "id",
            "within": ["angle", "noise"],
            "between": [],
            "observed": [],
        }
    )
    (HERE / "designs.json").write_text(json.dumps(designs, indent=1) + "\n")


if __name__ == "__main__":
    main()
