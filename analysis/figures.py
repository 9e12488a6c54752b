"""The paper's figures: ratings per animation type and emotion (Figures 4-5), keyframe counts (Figure 3).

"Figure 4. Cartooniness ratings for the unrefined experiment. The bars show
the [...] ratings averaged over all the participants for each emotion."
Bars are the means of the participants' means (over examples and
repetitions), whiskers one standard error of those participant means.
"Figure 3. Average number of keyframes for a 4-second animation clip for the
motion captured curve and the three different pattern-matching methods."
"""

from __future__ import annotations

import io
import json
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from analysis.responses import experiment_data, load_responses
from common.atomic import atomic_path
from common.errors import ToonfaceError
from data_schema.names import (
    CONDITION_NAMES,
    EMOTION_ADJECTIVES,
    EMOTIONS,
    EXPERIMENT_CONDITIONS,
    QUESTION_IDS,
    QUESTION_NAMES,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes

# grey levels and hatches that survive black-and-white print
EMOTION_STYLE = {"anger": ("#4d4d4d", ""), "happiness": ("#bfbfbf", "//")}
METHOD_NAMES = {"mocap": "motion capture", "distance": "distance measure", "sax": "SAX", "hmm": "HMM"}


def _wrap(label: str) -> str:
    """Two-line tick labels so that neighbours never overlap."""
    if len(label) <= 8:
        return label
    if " " in label:
        return label.replace(" ", "\n")
    return label.replace("-", "-\n", 1)


def rating_summary(data: pd.DataFrame, question: str, conditions: Iterable[str]) -> pd.DataFrame:
    """Mean and standard error over participants of their mean rating per condition and emotion."""
    rows = data[data["question"] == question]
    per = rows.groupby(["participant", "condition", "emotion"])["rating"].mean().reset_index()
    agg = per.groupby(["condition", "emotion"])["rating"].agg(["mean", "std", "count"]).reset_index()
    agg["se"] = agg["std"] / np.sqrt(agg["count"])
    agg["condition"] = pd.Categorical(agg["condition"], categories=list(conditions))
    return agg.sort_values(["condition", "emotion"]).reset_index(drop=True)


def _figure(width: float, height: float) -> tuple[Figure, Axes]:
    """A figure with one axes, outside pyplot (no figure manager to import, register or close)."""
    fig = Figure(figsize=(width, height))
    return fig, fig.subplots()


def _drawn(fig: Figure, png_name: str) -> dict[str, bytes]:
    """The figure as ``{png_name: PNG, its .svg name: SVG}``, drawn in memory."""
    out = {}
    for name, fmt in ((png_name, "png"), (str(Path(png_name).with_suffix(".svg")), "svg")):
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=200, bbox_inches="tight")
        out[name] = buf.getvalue()
    return out


def write_figures(files: dict[str, bytes], out_dir: str | Path) -> list[Path]:
    """Write ``{file name: content}`` into the existing folder ``out_dir``, each file atomically."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        raise ToonfaceError("output folder does not exist", path=out_dir)
    written = []
    for name, content in files.items():
        with atomic_path(out_dir / name) as tmp:
            tmp.write_bytes(content)
        written.append(out_dir / name)
    return written


def rating_figures(
    responses: str | Path | Iterable[str | Path],
    experiment: str,
    out_dir: str | Path,
    data: pd.DataFrame | None = None,
) -> list[Path]:
    """One bar chart per question: mean rating per animation type and emotion, with SE bars.

    Parameters
    ----------
    responses : path or paths
        psych-DS folder(s) or response CSV(s).
    experiment : {"unrefined", "refined"}
        5 animation types (Figure 4) or 7 with the refined ones (Figure 5).
    out_dir : path
        Existing folder; gets ``ratings_<experiment>_<question>.png`` and ``.svg``.
    data : DataFrame, optional
        What :func:`analysis.responses.load_responses` returned for
        ``responses`` (read once for several tables and figures).

    Returns
    -------
    list of Path
        The files written (PNG and SVG per question).
    """
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        raise ToonfaceError("output folder does not exist", path=out_dir)
    files = rating_figure_files(load_responses(responses) if data is None else data, experiment)
    return write_figures(files, out_dir)


def rating_figure_files(
    responses: pd.DataFrame, experiment: str, questions: Iterable[str] | None = None
) -> dict[str, bytes]:
    """The files of :func:`rating_figures` as ``{file name: content}``, written nowhere.

    ``responses`` is what :func:`analysis.responses.load_responses` returned;
    ``questions`` limits the charts to those questions (a question nobody
    answered gives none).  The function reads and writes no file, so another
    process can run it (the protocol's analysis stage does); the bytes are
    those :func:`rating_figures` writes (``tests/test_analysis_tables.py``).
    """
    data = experiment_data(responses, experiment)
    conditions = [c for c in EXPERIMENT_CONDITIONS[experiment] if c in set(data["condition"])]
    files: dict[str, bytes] = {}
    for q in QUESTION_IDS if questions is None else questions:
        summ = rating_summary(data, q, conditions)
        if summ.empty:
            continue
        n = int(data.loc[data["question"] == q, "participant"].nunique())
        fig, ax = _figure(1.1 * len(conditions) + 1.5, 3.6)
        width = 0.38
        x = np.arange(len(conditions))
        for k, emo in enumerate(EMOTIONS):
            s = summ[summ["emotion"] == emo].set_index("condition").reindex(conditions)
            color, hatch = EMOTION_STYLE[emo]
            ax.bar(
                x + (k - 0.5) * width,
                s["mean"],
                width,
                yerr=s["se"],
                capsize=3,
                color=color,
                hatch=hatch,
                edgecolor="black",
                linewidth=0.6,
                label=EMOTION_ADJECTIVES[emo],
                error_kw={"elinewidth": 0.8},
            )
        ax.set_xticks(x, [_wrap(CONDITION_NAMES[c]) for c in conditions], fontsize=9)
        ax.set_ylim(1, 7)
        ax.set_yticks(range(1, 8))
        ax.set_ylabel(f"{QUESTION_NAMES[q]} (1-7)", fontsize=10)
        ax.set_title(f"{QUESTION_NAMES[q]}, {experiment} experiment (n = {n}, mean ± SE)", fontsize=10)
        ax.legend(frameon=False, fontsize=9, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.2))
        ax.spines[["top", "right"]].set_visible(False)
        ax.grid(axis="y", color="0.85", linewidth=0.6)
        ax.set_axisbelow(True)
        files.update(_drawn(fig, f"ratings_{experiment}_{q}.png"))
    if not files and questions is None:
        raise ToonfaceError("no ratings to plot")
    return files


def _read_report(path: Path) -> dict:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ToonfaceError("report file not found", path=path) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ToonfaceError(f"not JSON ({exc})", path=path) from None
    if not isinstance(doc, dict) or doc.get("schema") != "toonface.report/1":
        raise ToonfaceError("not a toonface.report/1 stylize report", path=path)
    total = doc.get("total") or {}
    for key in ("keys_in", "keys_out"):
        if not isinstance(total.get(key), int) or total[key] < 0:
            raise ToonfaceError(f"total.{key} is missing or not a count", path=path)
    if not isinstance(doc.get("method"), str):
        raise ToonfaceError("no method named", path=path)
    return doc


def keyframe_counts(report_paths: Iterable[str | Path]) -> pd.DataFrame:
    """Average keys per clip: ``mocap`` (keys_in, one per take) and each method (keys_out)."""
    rows = []
    takes: dict[str, int] = {}
    for p in report_paths:
        doc = _read_report(Path(p))
        rows.append({"method": doc["method"], "keys": doc["total"]["keys_out"]})
        takes.setdefault(str(doc.get("take", p)), doc["total"]["keys_in"])
    if not rows:
        raise ToonfaceError("no stylize reports given")
    df = pd.DataFrame(rows + [{"method": "mocap", "keys": k} for k in takes.values()])
    out = df.groupby("method")["keys"].agg(["mean", "count"]).reset_index()
    order = {m: i for i, m in enumerate(METHOD_NAMES)}
    return out.sort_values("method", key=lambda s: s.map(lambda m: order.get(m, 99))).reset_index(drop=True)


def keyframe_figure(report_paths: Iterable[str | Path], out: str | Path) -> Path:
    """Figure 3: average keyframes per clip for motion capture and each matching method.

    Writes ``out`` (PNG) and the SVG beside it; returns the PNG path.
    """
    out = Path(out)
    counts = keyframe_counts(report_paths)
    mocap = float(counts.loc[counts["method"] == "mocap", "mean"].iloc[0])
    fig, ax = _figure(4.8, 3.4)
    names = [_wrap(METHOD_NAMES.get(m, m)) for m in counts["method"]]
    colors = ["#4d4d4d" if m == "mocap" else "#bfbfbf" for m in counts["method"]]
    bars = ax.bar(names, counts["mean"], color=colors, edgecolor="black", linewidth=0.6)
    for b, (m, v) in zip(bars, zip(counts["method"], counts["mean"], strict=True), strict=True):
        label = f"{v:.0f}" if m == "mocap" else f"{v:.0f}\n(−{100 * (1 - v / mocap):.0f} %)"
        ax.annotate(
            label,
            (b.get_x() + b.get_width() / 2, v),
            ha="center",
            va="bottom",
            fontsize=9,
            xytext=(0, 2),
            textcoords="offset points",
        )
    ax.set_ylabel("keyframes per clip (mean)", fontsize=10)
    ax.set_ylim(0, mocap * 1.25)
    ax.set_title(f"Keyframes per clip ({int(counts['count'].max())} clips per method)", fontsize=10)
    ax.spines[["top", "right"]].set_visible(False)
    ax.tick_params(axis="x", labelsize=9)
    write_figures(_drawn(fig, out.name), out.parent)
    return out
