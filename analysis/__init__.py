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

from analysis._anova import COLUMNS, AnovaFit, fit_mixed_anova, mixed_anova
from analysis._design import AnalysisWarning, CellMeans, cell_means
from analysis._posthoc import NewmanKeuls, compare_means, effect_means, newman_keuls, newman_keuls_fit
from analysis._ptukey import studentized_range_isf, studentized_range_sf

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
