"""Time the paper's full model and every post hoc comparison for growing studies.

    .venv/bin/python benchmarks/analysis_bench.py [--sizes 18,1000,10000] [--repeat 3]

For each size: long-format answers of one question (5 animation types x 2
emotions x 2 examples x 3 repetitions per participant, sex between, 7/11
female/male proportions), then ``mixed_anova`` (averaging included) and
Newman-Keuls for all 7 effects.  Prints the best of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np
import pandas as pd

from analysis import cell_means, fit_mixed_anova, newman_keuls_fit

CONDITIONS = ["artist", "mocap", "distance", "sax", "hmm"]
EMOTIONS = ["anger", "happiness"]
EFFECTS = [
    "sex",
    "condition",
    "emotion",
    "sex:condition",
    "sex:emotion",
    "condition:emotion",
    "sex:condition:emotion",
]


def answers(n: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    cells = list(itertools.product(CONDITIONS, EMOTIONS, range(2), range(3)))
    cond = np.array([c[0] for c in cells])
    emo = np.array([c[1] for c in cells])
    effect = np.array(
        [
            [5.5, 4.4, 3.9, 3.8, 4.6][CONDITIONS.index(c)] - 0.4 * (e == "happiness")
            for c, e in zip(cond, emo, strict=True)
        ]
    )
    latent = effect[None, :] + rng.normal(0, 0.5, (n, 1)) + rng.normal(0, 0.9, (n, len(cells)))
    ratings = np.clip(np.rint(latent), 1, 7).astype(int)
    n_f = round(n * 7 / 18)
    sex = np.where(np.arange(n) < n_f, "female", "male")
    return pd.DataFrame(
        {
            "participant": np.repeat([f"P{i:05d}" for i in range(n)], len(cells)),
            "sex": np.repeat(sex, len(cells)),
            "condition": np.tile(cond, n),
            "emotion": np.tile(emo, n),
            "rating": ratings.ravel(),
        }
    )


def run(df: pd.DataFrame) -> tuple[float, float]:
    t0 = time.perf_counter()
    cells = cell_means(df, "rating", "participant", ["condition", "emotion"], ["sex"])
    fit = fit_mixed_anova(cells, observed=["sex"])
    t1 = time.perf_counter()
    for e in EFFECTS:
        newman_keuls_fit(fit, e)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="18,1000,10000")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    run(answers(18))  # warm the quadrature caches and imports once
    print(f"{'participants':>12} {'rows':>9} {'anova s':>9} {'post hoc s':>11} {'total s':>9}")
    for n in (int(x) for x in args.sizes.split(",")):
        df = answers(n)
        best = min((run(df) for _ in range(args.repeat)), key=sum)
        print(f"{n:>12} {len(df):>9} {best[0]:>9.3f} {best[1]:>11.3f} {sum(best):>9.3f}")


if __name__ == "__main__":
    main()
