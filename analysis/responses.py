"""Reading the study's response files and shaping them the way the paper analysed them.

A response dataset is a psych-DS folder (``dataset_description.json`` and
``data/study-<name>_subject-<id>_session-<n>_data.csv``) or plain CSVs with
the columns of :mod:`data_schema.responses`; every file is schema-validated.

For the refined table (the paper's Table 2) each experiment-2 participant's
refined ratings are joined with that person's experiment-1 ratings (by
``exp1_participant``), giving seven animation types.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Literal

import pandas as pd

from common.errors import ToonfaceError
from data_schema.names import EMOTIONS, EXPERIMENT_CONDITIONS, QUESTION_IDS


def response_files(path: str | Path) -> list[Path]:
    """The response CSVs of a psych-DS folder, or the file itself."""
    path = Path(path)
    if path.is_dir():
        if not (path / "dataset_description.json").is_file():
            raise ToonfaceError("not a psych-DS dataset (no dataset_description.json)", path=path)
        files = sorted((path / "data").rglob("*_data.csv")) if (path / "data").is_dir() else []
        if not files:
            raise ToonfaceError("psych-DS dataset has no data/*_data.csv files", path=path)
        return files
    if not path.exists():
        raise ToonfaceError("response file or folder not found", path=path)
    return [path]


def load_responses(paths: str | Path | Iterable[str | Path]) -> pd.DataFrame:
    """Read and validate every response file; one table with a ``source_file`` column.

    The table is the concatenation of :func:`data_schema.responses.read_responses`
    of each file, in order (``tests/test_analysis_tables.py`` checks both ways
    give equal tables).  When every file has the response columns in order,
    rows, and the same column types as read, the files are validated as one
    table (the schema's checks are per value, so the verdict is the same, and
    pandera's cost is per call: 16 files take a sixth of the time); otherwise,
    or if that fails, file by file, so that an error names its file and line.
    """
    from data_schema.responses import read_responses  # pandera: only where files are read

    if isinstance(paths, (str, Path)):
        paths = [paths]
    files = [f for p in paths for f in response_files(p)]
    if not files:
        raise ToonfaceError("no response files given")
    together = _read_together(files)
    if together is not None:
        return together
    frames = []
    for f in files:
        df = read_responses(f)
        df["source_file"] = str(f)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def _read_together(files: list[Path]) -> pd.DataFrame | None:
    """The files read as :func:`read_responses` reads them and validated as one table, or None."""
    from data_schema.responses import RESPONSE_COLUMNS, RESPONSE_READ_DTYPES, validate_responses

    raws = []
    for f in files:
        try:
            df = pd.read_csv(f, dtype=RESPONSE_READ_DTYPES)
        except (OSError, ValueError, UnicodeDecodeError):  # pandas' parser errors are ValueErrors
            return None
        if list(df.columns) != list(RESPONSE_COLUMNS) or df.empty:
            return None
        raws.append(df)
    if any(list(df.dtypes) != list(raws[0].dtypes) for df in raws):
        return None
    try:
        table = validate_responses(pd.concat(raws, ignore_index=True), files[0])
    except ToonfaceError:
        return None
    sources = pd.concat([pd.Series(str(f), index=df.index) for f, df in zip(files, raws, strict=True)])
    table["source_file"] = sources.to_numpy()
    return table


def _check_values(df: pd.DataFrame, experiment: str) -> None:
    allowed = {
        "condition": EXPERIMENT_CONDITIONS[experiment],
        "emotion": EMOTIONS,
        "question": QUESTION_IDS,
    }
    for col, ok in allowed.items():
        bad = df.loc[~df[col].isin(ok)]
        if len(bad):
            r = bad.iloc[0]
            raise ToonfaceError(
                f"column {col!r} has unknown value {r[col]!r} (participant {r['participant']}); "
                f"expected one of {list(ok)}",
                path=r.get("source_file"),
            )


def experiment_data(df: pd.DataFrame, experiment: Literal["unrefined", "refined"]) -> pd.DataFrame:
    """The rows the paper's Table 1 (``unrefined``) or Table 2 (``refined``) analyses.

    For ``refined`` the participant key becomes the experiment-1 id, so a
    person's refined and unrefined answers are one participant's data; an
    experiment-1 participant who did not take part in experiment 2 is not in
    Table 2 (the paper: 14 of 18).

    Raises
    ------
    ToonfaceError
        Unknown condition/emotion/question ids, refined rows whose
        experiment-1 participant has no experiment-1 rows, no rows at all.
    """
    if experiment not in EXPERIMENT_CONDITIONS:
        raise ToonfaceError(f"experiment must be 'unrefined' or 'refined', not {experiment!r}")
    exp1 = df[df["experiment"] == "unrefined"]
    if experiment == "unrefined":
        if exp1.empty:
            raise ToonfaceError("no experiment-1 (unrefined) rows in the responses")
        _check_values(exp1, "unrefined")
        return exp1.copy()
    exp2 = df[df["experiment"] == "refined"].copy()
    if exp2.empty:
        raise ToonfaceError("no experiment-2 (refined) rows in the responses")
    _check_values(exp2, "refined")
    _check_values(exp1, "unrefined")
    known = set(exp1["participant"])
    orphan = sorted(set(exp2["exp1_participant"]) - known)
    if orphan:
        raise ToonfaceError(
            f"refined participants' experiment-1 ids {orphan} have no experiment-1 rows "
            "(give both experiments' files)"
        )
    exp2["participant"] = exp2["exp1_participant"]
    joined = pd.concat([exp1[exp1["participant"].isin(set(exp2["participant"]))], exp2], ignore_index=True)
    return joined
