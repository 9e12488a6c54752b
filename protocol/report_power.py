"""The report's section on the model observers, the design's calibration and its power.

Written by the report stage from the study stage's ``properties.json`` (what
the observers saw of each clip) and the run's config:

- which properties drive each question (the ``[simulation.model]`` weights, in words);
- the null calibration: simulated studies of the run's experiment-1 design in
  which every condition shows the same clip; the rejection rate of each effect
  at every alpha, uncorrected and Greenhouse-Geisser (``null_calibration.png``);
- the power of every effect for 10, 18, 30 and 50 participants, model
  observers on this run's clips (``power.png``, ``power.json``).

``tests/test_protocol_report_power.py`` builds the section and checks its figures.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from common.atomic import atomic_path, atomic_write
from data_schema.clip_properties import PropertiesFile, load_properties
from data_schema.protocol import ProtocolConfig
from data_schema.simulation import RatingModel
from protocol.report_html import Section

__all__ = ["COUNTS", "observer_words", "power_section", "same_clip"]

COUNTS: tuple[int, ...] = (10, 18, 30, 50)
QUESTION_WORDS = {"expressive": "expressiveness", "appealing": "appeal", "cartoony": "cartooniness",
                  "message": "conveying the message"}  # fmt: skip
PROPERTY_WORDS = {
    "style_distance": ("likeness to the artist library", -1),
    "rms_to_mocap": ("fidelity to the performance", -1),
    "log_jitter": ("jitter", 1),
    "range": ("range of expression", 1),
    "lr_asymmetry": ("left/right asymmetry", 1),
    "holds": ("holds", 1),
    "motion_energy": ("motion on screen", 1),
}  # (words, +1 if the words name the property, -1 if its opposite)


def observer_words(model: RatingModel) -> str:
    """What drives each question, in words: "appeal falls with jitter (-0.5) and ..."."""
    parts = []
    for q, words in QUESTION_WORDS.items():
        per = model.weights.get(q, {})  # type: ignore[call-overload]
        if not per:
            parts.append(f"{words}: nothing (noise only)")
            continue
        terms = []
        for name, w in sorted(per.items(), key=lambda kv: -abs(kv[1])):
            what, sign = PROPERTY_WORDS[name]
            terms.append(f"{'rises' if w * sign > 0 else 'falls'} with {what} ({name} {w:+g})")
        parts.append(f"{words} " + ", ".join(terms))
    return "; ".join(parts)


def same_clip(props: PropertiesFile) -> PropertiesFile:
    """The properties file of a study in which every clip is the first clip (the null)."""
    first = props.clips[0].properties
    return props.model_copy(
        update={"clips": [c.model_copy(update={"properties": dict(first)}) for c in props.clips]}
    )


def _pooled(pv: dict[tuple[str, str], np.ndarray], effect: str) -> np.ndarray:
    """One effect's p values of every question, end to end."""
    return np.concatenate([v for (_, e), v in pv.items() if e == effect])


def _calibration_figure(pv: dict[str, dict[tuple[str, str], np.ndarray]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    alphas = np.linspace(0, 0.2, 81)
    for ax, (corr, label) in zip(
        axes, (("none", "uncorrected F"), ("gg", "Greenhouse-Geisser")), strict=True
    ):
        for effect, colour in (("condition", "C0"), ("emotion", "C1"), ("sex", "C2")):
            ps = _pooled(pv[corr], effect)
            ax.plot(alphas, [np.mean(ps < a) for a in alphas], color=colour, label=effect)
        ax.plot([0, 0.2], [0, 0.2], color="grey", lw=0.8, ls=":")
        ax.axvline(0.05, color="grey", lw=0.6, ls="--")
        ax.fill_between([0, 0.2], [0 - 0.015, 0.2 - 0.015], [0.015, 0.215], color="grey", alpha=0.12, lw=0)
        ax.set_xlabel("alpha")
        ax.set_title(label, fontsize=10)
        ax.set_xlim(0, 0.2)
        ax.set_ylim(0, 0.22)
    axes[0].set_ylabel("rejection rate")
    axes[1].legend(fontsize=8, loc="upper left")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def power_section(config: ProtocolConfig, properties: Path, work: Path, reps: int = 1000) -> Section:
    """The section (module docstring); figures and ``power.json`` go to ``work``."""
    # the simulation brings pandas and scipy.stats: imported by the report stage, not by every
    # `toonface protocol` command (protocol.pipeline imports this module)
    from protocol.power import design_from_config, null_calibration, observer_power, observer_z, power_plot

    s = Section("Model observers, calibration and power", "power")
    model = config.simulation.model
    s.note(
        "The simulated participants are model observers, not people: each answer is computed from measured "
        "properties of the clip on screen (study/observer.py): a latent score, linear in the clip's "
        "standardized properties, plus the participant's random intercept and slopes and noise per answer, "
        "cut into the 1..7 scale by fixed thresholds. No rating of the paper is in the model; its weights "
        "were chosen a priori (study/README.md). What drives each question: " + observer_words(model) + ". "
        "Tables 1 and 2 therefore show what these measures say about the clips, under that model; they "
        "say nothing about how people would rate them."
    )
    if not properties.is_file():
        s.note("The study stage wrote no clip properties, so there is no power analysis in this run.")
        return s
    props = load_properties(properties)
    design = design_from_config(config)
    seed = config.seed
    n = config.simulation.participants
    pv = {
        corr: null_calibration(replace(design, correction=corr), model, same_clip(props), n, reps, seed)  # type: ignore[arg-type]
        for corr in ("none", "gg")
    }
    png = work / "null_calibration.png"
    _calibration_figure(
        pv, png, f"{reps} simulated studies of {n} participants; every condition shows the same clip"
    )
    rows = [
        ["effect", "studies", "rejected at .05, uncorrected (mean over the questions)", "rejected at .05, GG"]
    ]
    for effect in ("condition", "emotion", "sex", "condition:emotion", "sex:condition"):
        a = _pooled(pv["none"], effect)
        b = _pooled(pv["gg"], effect)
        se = np.sqrt(0.05 * 0.95 / reps)  # the questions share their participants: count studies, not tests
        rows.append([effect, reps, f"{np.mean(a < 0.05):.3f} (+/- {2 * se:.3f})", f"{np.mean(b < 0.05):.3f}"])
    gg_condition = float(np.mean(_pooled(pv["gg"], "condition") < 0.05))
    s.p(
        f"Calibration: {reps} simulated studies of this design ({n} participants, "
        f"{round(design.share * n)} female; {' x '.join(f'{len(v)} {k}' for k, v in design.within.items())} "
        "within, sex between; the type-3 mixed ANOVA of the tables) in which every condition shows the same "
        "clip. Each effect should be rejected at the rate alpha; the grey band is alpha +/- 0.015. The "
        f"Greenhouse-Geisser test of the animation type is conservative here ({gg_condition:.3f} at alpha "
        ".05), as GG is when sphericity holds (the observer's cells are exchangeable when nothing "
        "differs): its epsilon estimate falls below the true 1, the more so the fewer the participants."
    )
    s.table(rows)
    s.img(png, "Null calibration: rejection rate against alpha when nothing differs (dotted: the ideal).")
    counts = sorted(set(COUNTS) | {n})
    z = observer_z(design, model, props)
    power = observer_power(design, model, z, counts, reps, seed)
    with atomic_write(work / "power.json") as fh:
        doc: dict[str, Any] = {
            "design": design.describe(),
            "alpha": design.alpha,
            "reps": reps,
            "effects": power,
        }
        json.dump(doc, fh, indent=1)
    ppng = work / "power.png"
    power_plot(
        power, ppng, design.alpha, f"{reps} simulated studies per count; model observers on this run's clips"
    )
    main = [r for r in power if r["effect"] in ("condition", "emotion", "condition:emotion")]
    table = [["question", "effect", *[f"n={c}" for c in counts]]]
    for q in design.questions:
        for e in ("condition", "emotion", "condition:emotion"):
            vals = {r["participants"]: r["power"] for r in main if r["question"] == q and r["effect"] == e}
            table.append([QUESTION_WORDS.get(q, q), e, *[f"{vals[c]:.2f}" for c in counts]])
    s.p(
        f"Power (GG-corrected, alpha {design.alpha:g}) of the within effects for "
        f"{', '.join(map(str, counts))} "
        f"participants: {reps} simulated studies per count, model observers on this run's clips (their "
        "measured differences are the effect). Every effect of every question is in power.json "
        "(toonface study power --protocol study/protocol.toml --properties study/properties.json "
        "--participants 10,18,30,50 --json gives the same numbers)."
    )
    s.table(table)
    s.img(ppng, "Power against participants, per question and effect (bars: 2 Monte Carlo standard errors).")
    return s
