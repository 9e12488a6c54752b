"""The design's power and calibration, simulated through the project's mixed ANOVA (``toonface study power``).

Many whole studies of the protocol's experiment-1 design (animation type x
emotion within, participant sex between; each clip rated ``repetitions``
times per question; answers averaged per participant and cell, as the
analysis does) are simulated at once and tested with the vectorized type-3
mixed ANOVA (:func:`analysis.power_anova.batch_mixed_anova`, checked against
:func:`analysis.mixed_anova`).  The power of an effect is its rejection rate
at ``alpha`` (Greenhouse-Geisser corrected by default), with the Monte Carlo
standard error ``sqrt(power (1 - power) / reps)``.

The effect comes from one of two places:

- the model observer (:mod:`study.observer`) on real clips: the clips'
  measured properties (``clips/properties.json``) and ``[simulation.model]``
  (:func:`observer_power`);
- given cell means, an sd and a correlation: participants' cell means drawn
  from a normal with compound symmetry (:func:`cell_means_power`; its
  one-way case agrees with ``pingouin.power_rm_anova``,
  ``tests/test_study_power.py``).

:func:`null_calibration` is the type I error when nothing differs (every
condition shows the same clip).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from analysis.power_anova import BatchEffect, batch_mixed_anova
from common.cli import Parser
from common.errors import ToonfaceError
from data_schema.clip_properties import PropertiesFile, load_properties
from data_schema.protocol import ProtocolConfig
from data_schema.simulation import RatingModel
from study.observer import sample_ratings, standardize

__all__ = [
    "PowerDesign",
    "cell_means_power",
    "design_from_config",
    "main",
    "null_calibration",
    "observer_power",
    "observer_z",
]

MIN_REPS = 100
Correction = Literal["gg", "none"]


@dataclass(frozen=True)
class PowerDesign:
    """What is simulated: the within factors and their levels, the between factor, the answers."""

    within: dict[str, list[str]]
    between: str | None = "sex"
    share: float = 7 / 18  # fraction of participants in the first between group (the paper: 7 of 18 female)
    examples: int = 2
    repetitions: int = 3
    questions: list[str] = field(default_factory=lambda: ["expressive", "appealing", "cartoony", "message"])
    alpha: float = 0.05
    correction: Correction = "gg"

    @property
    def groups(self) -> int:
        return 2 if self.between else 1

    @property
    def cells(self) -> int:
        return int(np.prod([len(v) for v in self.within.values()]))

    def codes(self, n: int) -> NDArray[np.int_] | None:
        """Each participant's between group (the first ``round(n share)``, at least one per group, are 0)."""
        if not self.between:
            return None
        first = min(max(1, round(n * self.share)), n - 1)
        return (np.arange(n) >= first).astype(int)

    def check_participants(self, counts: Sequence[int]) -> None:
        """One-line ToonfaceError for a count the ANOVA cannot test."""
        for n in counts:
            if n < self.groups:
                raise ToonfaceError(
                    f"--participants {n} is below the {self.groups} groups of the design "
                    f"({self.between or 'one group'}): every group needs a participant"
                )
            if n <= self.groups:
                raise ToonfaceError(
                    f"--participants {n}: {self.groups} groups leave no error df; give more than that"
                )

    def describe(self) -> dict[str, Any]:
        d = asdict(self)
        d["within"] = {k: list(v) for k, v in self.within.items()}
        return d


def design_from_config(config: ProtocolConfig, correction: Correction = "gg") -> PowerDesign:
    """Experiment 1 of a protocol: its conditions x emotions, sex between, its examples and repetitions."""
    st, sim = config.study, config.simulation
    return PowerDesign(
        within={"condition": list(st.conditions), "emotion": list(st.emotions)},
        between="sex",
        share=sim.female / sim.participants,
        examples=st.examples,
        repetitions=st.repetitions,
        questions=[q.id for q in st.questions],
        alpha=config.analysis.alpha,
        correction=correction,
    )


def observer_z(design: PowerDesign, model: RatingModel, props: PropertiesFile) -> NDArray[np.float64]:
    """(clips, properties) z scores of the design's clips, in (condition, emotion, example) order."""
    z = standardize(props, model.properties_used())
    by_key = {(c.condition, c.emotion, c.example): c.clip_id for c in props.clips}
    conds, emos = design.within["condition"], design.within.get("emotion", [None])
    rows = []
    for c in conds:
        for e in emos:
            for x in range(1, design.examples + 1):
                cid = by_key.get((c, e, x))
                if cid is None:
                    raise ToonfaceError(f"the properties file has no clip of {c} {e} example {x}")
                rows.append(z[cid])
    return np.array(rows).reshape(len(rows), len(model.properties_used()))


def _chunks(reps: int, per_study: int) -> list[int]:
    size = max(1, min(reps, 4_000_000 // max(1, per_study)))
    return [min(size, reps - i) for i in range(0, reps, size)]


def _p(eff: BatchEffect, correction: Correction) -> NDArray[np.float64]:
    return eff.p_gg if correction == "gg" else eff.p


def _power_rows(
    design: PowerDesign,
    counts: Sequence[int],
    reps: int,
    pvalues: Callable[[int], dict[tuple[str, str], NDArray[np.float64]]],
) -> list[dict[str, Any]]:
    """One row per (question, effect) and participant count from ``pvalues(n)``'s rejection rates."""
    _check(design, counts, reps)
    out = []
    for n in counts:
        for (q, effect), p in pvalues(n).items():
            power = float(np.mean(p < design.alpha))
            out.append(
                {"question": q, "effect": effect, "participants": n, "power": power,
                 "mc_se": math.sqrt(power * (1 - power) / p.size)}
            )  # fmt: skip
    return out


def observer_pvalues(
    design: PowerDesign, model: RatingModel, z: NDArray[np.float64], n: int, reps: int, seed: int
) -> dict[tuple[str, str], NDArray[np.float64]]:
    """Every (question, effect)'s p values over ``reps`` simulated studies of ``n`` model observers."""
    rng = np.random.default_rng([seed, n])
    codes = design.codes(n)
    between = (design.between, codes) if design.between else None
    names = model.properties_used()
    n_levels = [len(v) for v in design.within.values()]
    q_n, c_n = len(design.questions), z.shape[0]
    got: dict[tuple[str, str], list[NDArray[np.float64]]] = {}
    for s in _chunks(reps, n * q_n * c_n * design.repetitions):
        r = sample_ratings(model, z, design.questions, names, s, n, design.repetitions, rng)
        cells = r.reshape(s, n, q_n, *n_levels, design.examples, design.repetitions).astype(float)
        cells = cells.mean(axis=(-1, -2)).reshape(s, n, q_n, -1)
        for qi, q in enumerate(design.questions):
            fits = batch_mixed_anova(
                cells[:, :, qi], dict(zip(design.within, n_levels, strict=True)), between
            )
            for name, eff in fits.items():
                got.setdefault((q, name), []).append(_p(eff, design.correction))
    return {k: np.concatenate(v) for k, v in got.items()}


def observer_power(
    design: PowerDesign,
    model: RatingModel,
    z: NDArray[np.float64],
    counts: Sequence[int],
    reps: int = 1000,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """Power of every effect of every question, for each participant count (model observers, real clips)."""
    return _power_rows(design, counts, reps, lambda n: observer_pvalues(design, model, z, n, reps, seed))


def cell_means_pvalues(
    design: PowerDesign, means: NDArray[np.float64], sd: float, corr: float, n: int, reps: int, seed: int
) -> dict[str, NDArray[np.float64]]:
    """Every effect's p values, participants' cell means normal around ``means`` (compound symmetry)."""
    if not 0 <= corr < 1:
        raise ToonfaceError(f"--corr must be in [0, 1), not {corr}")
    if sd <= 0:
        raise ToonfaceError(f"--sd must be positive, not {sd}")
    means = np.asarray(means, float)
    if means.size != design.cells:
        raise ToonfaceError(f"{means.size} cell means given; the design has {design.cells} cells")
    rng = np.random.default_rng([seed, n, 1])
    codes = design.codes(n)
    between = (design.between, codes) if design.between else None
    levels = {k: len(v) for k, v in design.within.items()}
    got: dict[str, list[NDArray[np.float64]]] = {}
    for s in _chunks(reps, n * design.cells):
        shared = rng.standard_normal((s, n, 1)) * math.sqrt(corr)
        own = rng.standard_normal((s, n, design.cells)) * math.sqrt(1 - corr)
        y = means[None, None, :] + sd * (shared + own)
        for name, eff in batch_mixed_anova(y, levels, between).items():
            got.setdefault(name, []).append(_p(eff, design.correction))
    return {k: np.concatenate(v) for k, v in got.items()}


def cell_means_power(
    design: PowerDesign,
    means: Sequence[float],
    sd: float,
    corr: float,
    counts: Sequence[int],
    reps: int = 1000,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """Power of every effect from given cell means (``itertools.product`` order of the within levels)."""

    def pvalues(n: int) -> dict[tuple[str, str], NDArray[np.float64]]:
        pv = cell_means_pvalues(design, np.asarray(means, float), sd, corr, n, reps, seed)
        return {("given", k): v for k, v in pv.items()}

    return _power_rows(design, counts, reps, pvalues)


def null_calibration(
    design: PowerDesign,
    model: RatingModel,
    props: PropertiesFile,
    n: int = 18,
    reps: int = 1000,
    seed: int = 0,
) -> dict[tuple[str, str], NDArray[np.float64]]:
    """The p values of every effect over ``reps`` studies whose clips are the properties file's.

    Give it a properties file in which every condition shows the same clip
    and each rejection rate should be ``alpha`` (``tests/test_study_power.py``).
    """
    _check(design, [n], reps)
    return observer_pvalues(design, model, observer_z(design, model, props), n, reps, seed)


def _check(design: PowerDesign, counts: Sequence[int], reps: int) -> None:
    if reps < MIN_REPS:
        raise ToonfaceError(f"--reps {reps} is below {MIN_REPS}: the Monte Carlo error would swamp the power")
    if not counts:
        raise ToonfaceError("--participants lists no count")
    design.check_participants(counts)


def power_table(rows: Sequence[dict[str, Any]]) -> str:
    """Power as text: one line per question and effect, one column per participant count."""
    counts = sorted({r["participants"] for r in rows})
    keys = list(dict.fromkeys((r["question"], r["effect"]) for r in rows))
    cell = {(r["question"], r["effect"], r["participants"]): r for r in rows}
    head = ["question", "effect", *[f"n={n}" for n in counts]]
    body = []
    for q, e in keys:
        vals = [cell.get((q, e, n)) for n in counts]
        body.append([q, e, *[f"{v['power']:.3f} ({v['mc_se']:.3f})" if v else "-" for v in vals]])
    widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in body]
    return "\n".join(lines) + "\n"


def power_plot(rows: Sequence[dict[str, Any]], path: str | Path, alpha: float, title: str = "") -> Path:
    """Power against participants, one panel per question, one line per effect (a PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from common.atomic import atomic_path

    questions = list(dict.fromkeys(r["question"] for r in rows))
    fig, axes = plt.subplots(1, len(questions), figsize=(3.4 * len(questions) + 1, 3.4), squeeze=False)
    for ax, q in zip(axes[0], questions, strict=True):
        for e in dict.fromkeys(r["effect"] for r in rows if r["question"] == q):
            pts = sorted((r["participants"], r["power"], r["mc_se"]) for r in rows
                         if r["question"] == q and r["effect"] == e)  # fmt: skip
            x, y, se = (np.array(v) for v in zip(*pts, strict=True))
            ax.errorbar(x, y, yerr=2 * se, marker="o", ms=3, capsize=2, label=e)
        ax.axhline(0.8, color="grey", lw=0.8, ls=":")
        ax.axhline(alpha, color="grey", lw=0.8, ls="--")
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(q)
        ax.set_xlabel("participants")
    axes[0][0].set_ylabel("power (rejection rate)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout(rect=(0, 0, 0.87, 1))
    fig.legend(handles, labels, fontsize=7, loc="center right")
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


def _counts(text: str) -> list[int]:
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--participants must be comma-separated integers, not {text!r}"
        ) from None


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--cell-means must be comma-separated numbers, not {text!r}"
        ) from None


def _beside(clips: Path) -> Path:
    """The properties of a clip manifest: beside it, or, for a protocol run's
    ``OUT/render/clips/manifest.json``, where its study stage wrote them (``OUT/study/``)."""
    here = clips.parent / "properties.json"
    run = clips.parent.parent.parent / "study" / "properties.json"
    if not here.is_file() and clips.parent.name == "clips" and clips.parent.parent.name == "render":
        return run if run.is_file() else here
    return here


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="toonface study power", description="power of the design's effects, by simulation")
    p.add_argument("--protocol", type=Path, help="protocol TOML (the design; default: the embedded default)")
    p.add_argument("--clips", type=Path, help="clip manifest; the clips' properties.json is beside it")
    p.add_argument("--properties", type=Path, help="properties (default: beside --clips or OUT/study/)")
    p.add_argument("--participants", type=_counts, required=True, help="participant counts, e.g. 10,18,30,50")
    p.add_argument("--reps", type=int, default=1000, help="simulated studies per count (at least 100)")
    p.add_argument("--seed", type=int, help="default: the protocol's seed")
    p.add_argument("--correction", choices=["gg", "none"], default="gg", help="Greenhouse-Geisser or none")
    p.add_argument(
        "--cell-means", type=_floats,
        help="instead of the observer: a mean per condition x emotion cell (product order), or per condition",
    )  # fmt: skip
    p.add_argument("--sd", type=float, default=1.0, help="--cell-means: sd of a participant's cell mean")
    p.add_argument("--corr", type=float, default=0.5, help="--cell-means: correlation between cells")
    p.add_argument("--json", action="store_true", help="print the JSON instead of the table")
    p.add_argument("--plot", type=Path, help="write a PNG of power against participants")
    return p


def main(argv: list[str] | None = None) -> int:
    """``toonface study power`` (module docstring); bad input is one line and exit 2."""
    from protocol.config import load_config

    args = build_parser().parse_args(argv)
    config, _, _ = load_config(args.protocol)
    design = design_from_config(config, args.correction)
    seed = config.seed if args.seed is None else args.seed
    if args.cell_means is not None:
        means = list(args.cell_means)
        k_c, k_e = len(design.within["condition"]), len(design.within["emotion"])
        if len(means) == k_c:
            means = [m for m in means for _ in range(k_e)]
        rows = cell_means_power(design, means, args.sd, args.corr, args.participants, args.reps, seed)
        source = f"given cell means, sd {args.sd:g}, correlation {args.corr:g}"
    else:
        if args.properties is None and args.clips is None:
            raise ToonfaceError("give --clips (its properties.json) or --properties, or --cell-means")
        path = args.properties or _beside(args.clips)
        if not path.is_file():
            raise ToonfaceError("no clip properties (toonface study properties writes them)", path=path)
        model = config.simulation.model
        z = observer_z(design, model, load_properties(path))
        rows = observer_power(design, model, z, args.participants, args.reps, seed)
        source = f"model observers on the clips of {path}"
    doc = {
        "design": {**design.describe(), "effect_source": source},
        "alpha": design.alpha,
        "reps": args.reps,
        "effects": rows,
    }
    if args.plot:
        power_plot(rows, args.plot, design.alpha, f"{args.reps} simulated studies per count; {source}")
    if args.json:
        print(json.dumps(doc, indent=1))
    else:
        sys.stdout.write(
            f"power at alpha {design.alpha:g} "
            f"({'GG-corrected' if design.correction == 'gg' else 'uncorrected'}), "
            f"{args.reps} simulated studies per count, {source}; (Monte Carlo se)\n" + power_table(rows)
        )
    return 0
