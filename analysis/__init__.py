"""toonface analysis stage: the paper's mixed ANOVA, Newman-Keuls post hoc, Tables 1-2, figures.

Public API (implementation in private modules):

- :func:`mixed_anova` (``_anova.py``): split-plot ANOVA, type 3/2 SS,
  Mauchly, Greenhouse-Geisser and Huynh-Feldt, partial and generalized eta squared.
- :func:`fit_mixed_anova` / :func:`cell_means`: the same from participants' cell means.
- :func:`newman_keuls` (``_posthoc.py``): repeated-measures Newman-Keuls of any effect.
- :func:`studentized_range_sf`: the studentized range upper tail.
- ``analysis.tables.make_tables``, ``analysis.figures.rating_figures``,
  ``analysis.figures.keyframe_figure``: the paper's Tables 1-2 and Figures 3-5.
"""

from typing import TYPE_CHECKING

# Each name is imported on first use (PEP 562): ``analysis.figures`` needs no
# statistics and ``analysis.tables`` no plotting, so neither pays the other's imports.
_HOME: dict[str, str] = {
    "COLUMNS": "analysis._anova",
    "AnovaFit": "analysis._anova",
    "fit_mixed_anova": "analysis._anova",
    "mixed_anova": "analysis._anova",
    "AnalysisWarning": "analysis._design",
    "CellMeans": "analysis._design",
    "cell_means": "analysis._design",
    "NewmanKeuls": "analysis._posthoc",
    "compare_means": "analysis._posthoc",
    "effect_means": "analysis._posthoc",
    "newman_keuls": "analysis._posthoc",
    "newman_keuls_fit": "analysis._posthoc",
    "studentized_range_isf": "analysis._ptukey",
    "studentized_range_sf": "analysis._ptukey",
}

if TYPE_CHECKING:
    from analysis._anova import COLUMNS, AnovaFit, fit_mixed_anova, mixed_anova
    from analysis._design import AnalysisWarning, CellMeans, cell_means
    from analysis._posthoc import NewmanKeuls, compare_means, effect_means, newman_keuls, newman_keuls_fit
    from analysis._ptukey import studentized_range_isf, studentized_range_sf


def __getattr__(name: str) -> object:
    if name not in _HOME:
        raise AttributeError(f"module 'analysis' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(_HOME[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOME])


__all__ = [
    "COLUMNS",
    "AnalysisWarning",
    "AnovaFit",
    "CellMeans",
    "NewmanKeuls",
    "cell_means",
    "compare_means",
    "effect_means",
    "fit_mixed_anova",
    "mixed_anova",
    "newman_keuls",
    "newman_keuls_fit",
    "studentized_range_isf",
    "studentized_range_sf",
]
