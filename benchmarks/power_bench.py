"""Benchmark: simulated studies of experiment 1 through the model observer and the batch ANOVA.

    .venv/bin/python benchmarks/power_bench.py [--studies 1000] [--participants 18] [--repeat 3]

Each study: 18 participants x 240 answers (5 animation types x 2 emotions x
2 examples x 3 repetitions x 4 questions) drawn from the default model
observer on clips with random standardized properties, averaged per cell,
and tested by the type-3 mixed ANOVA with Greenhouse-Geisser
(:func:`analysis.power_anova.batch_mixed_anova`) for every question.  It
prints the wall time (best of ``--repeat``) and, for scale, the time of
:func:`analysis.mixed_anova` (the per-study fit the tables use) on a few
studies.  Figures in ``benchmarks/power.md``.
"""

from __future__ import annotations

import argparse
import itertools
import os
import time

import numpy as np
import pandas as pd

from analysis import mixed_anova
from data_schema.simulation import RatingModel
from protocol.power import PowerDesign, observer_power


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--studies", type=int, default=1000)
    ap.add_argument("--participants", type=int, default=18)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    design = PowerDesign(within={"condition": ["artist", "mocap", "distance", "sax", "hmm"],
                                 "emotion": ["anger", "happiness"]})  # fmt: skip
    model = RatingModel()
    z = np.random.default_rng(0).standard_normal((20, len(model.properties_used())))
    answers = 20 * design.repetitions * len(design.questions)
    best = float("inf")
    for r in range(args.repeat):
        t0 = time.perf_counter()
        rows = observer_power(design, model, z, [args.participants], args.studies, seed=r)
        best = min(best, time.perf_counter() - t0)
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(f"{args.studies} studies x {args.participants} participants x {answers} answers, 4 questions x "
          f"{len(rows) // 4} effects: {best:.2f} s (best of {args.repeat})")  # fmt: skip
    # the per-study fit, for scale: 5 studies through analysis.mixed_anova (one question)
    rng = np.random.default_rng(1)
    cells = list(itertools.product(design.within["condition"], design.within["emotion"]))
    n, k = args.participants, 5
    t0 = time.perf_counter()
    for _ in range(k):
        rows_ = [{"participant": f"p{i}", "sex": "f" if i < 7 else "m", "condition": c, "emotion": e,
                  "rating": float(rng.integers(1, 8))} for i in range(n) for c, e in cells]  # fmt: skip
        mixed_anova(pd.DataFrame(rows_), "rating", "participant", ["condition", "emotion"], ["sex"])
    per = (time.perf_counter() - t0) / k
    print(f"analysis.mixed_anova: {per * 1000:.1f} ms per study and question "
          f"(x {args.studies} studies x 4 questions = {per * args.studies * 4:.0f} s)")  # fmt: skip


if __name__ == "__main__":
    main()
