"""The analysis result files: ANOVA and Newman-Keuls post hoc JSON.

``anova.schema.json`` and ``posthoc.schema.json`` next to this file are
generated from these models (``python -m data_schema.analysis``); a test
checks that the committed files match.  Fields that do not apply (e.g.
epsilons of a two-level effect) are ``null``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

HERE = Path(__file__).resolve().parent
Levels = dict[str, str | int | float]


class AnovaEffect(BaseModel):
    """One effect of the mixed ANOVA (univariate test)."""

    model_config = ConfigDict(extra="forbid")
    effect: str = Field(description="factors joined by ':', between factors first (afex's names)")
    factors: list[str]
    df1: float
    df2: float
    ss: float
    ss_error: float
    ms_error: float
    F: float | None
    p: float | None
    pes: float | None = Field(description="partial eta squared")
    ges: float | None = Field(description="generalized eta squared (Olejnik & Algina 2003)")
    eps_gg: float | None = Field(description="Greenhouse-Geisser epsilon (within effects with > 2 levels)")
    p_gg: float | None
    eps_hf: float | None = Field(description="Huynh-Feldt epsilon, R's (Lecoutre) form, not capped")
    p_hf: float | None = Field(description="p with min(1, eps_hf)")
    mauchly_w: float | None
    mauchly_p: float | None


class AnovaDocument(BaseModel):
    """``toonface analyze anova --json`` and ``anova_<question>.json`` of the tables."""

    model_config = ConfigDict(extra="forbid")
    schema_: str = Field("toonface.anova/1", alias="schema")
    design: dict[str, Any] = Field(description="dv, subject, within, between, ss_type, n_participants, ...")
    dropped_participants: list[str]
    effects: list[AnovaEffect]


class PosthocMean(BaseModel):
    model_config = ConfigDict(extra="forbid")
    levels: Levels
    mean: float
    n: int = Field(description="number of participant means averaged")


class PosthocPair(BaseModel):
    model_config = ConfigDict(extra="forbid")
    a: Levels = Field(description="the higher mean")
    b: Levels
    diff: float
    se: float
    q: float
    step: int = Field(description="number of ordered means the pair's range spans")
    df: float
    p: float
    significant: bool = Field(description="stepwise Newman-Keuls decision at alpha")


class PosthocError(BaseModel):
    model_config = ConfigDict(extra="forbid")
    ms: float
    df: float


class PosthocDocument(BaseModel):
    """``toonface analyze posthoc --json`` and ``posthoc_<question>_<effect>.json``."""

    model_config = ConfigDict(extra="forbid")
    schema_: str = Field("toonface.posthoc/1", alias="schema")
    effect: str
    question: str | None = None
    alpha: float
    error: PosthocError
    means: list[PosthocMean]
    pairs: list[PosthocPair]
    homogeneous_subsets: list[list[Levels]]


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if hasattr(x, "item"):
        return _clean(x.item())
    return x


def anova_document(fit: Any, **design: Any) -> dict:
    """The ANOVA JSON of an :class:`analysis.AnovaFit` (validated)."""
    cells = fit.cells
    effects = []
    for r in fit.table.to_dict("records"):
        r = {k: _clean(v) for k, v in r.items() if k != "kind"}
        r["factors"] = list(r["factors"])
        effects.append(r)
    doc = {
        "schema": "toonface.anova/1",
        "design": {
            "dv": cells.dv,
            "within": cells.within,
            "between": cells.between_factors,
            "ss_type": fit.ss_type,
            "n_participants": len(cells.subjects),
            **design,
        },
        "dropped_participants": list(fit.dropped_participants),
        "effects": effects,
    }
    return AnovaDocument.model_validate(doc).model_dump(by_alias=True, mode="json")


def posthoc_document(nk: Any, question: str | None = None) -> dict:
    """The post hoc JSON of an :class:`analysis.NewmanKeuls` (validated)."""
    doc = {"schema": "toonface.posthoc/1", **nk.to_dict(), "question": question}
    return PosthocDocument.model_validate(doc).model_dump(by_alias=True, mode="json")


def schemas() -> dict[str, dict]:
    """The JSON Schemas, keyed by file name."""
    return {
        "anova.schema.json": AnovaDocument.model_json_schema(by_alias=True),
        "posthoc.schema.json": PosthocDocument.model_json_schema(by_alias=True),
    }


def write_schemas(folder: Path = HERE) -> None:
    for name, schema in schemas().items():
        (folder / name).write_text(json.dumps(schema, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    write_schemas()
