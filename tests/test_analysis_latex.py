"""The LaTeX of Tables 1-2 typesets: pdflatex compiles it without an overfull line, the caption says it once.

The old ``{llll}`` tabular could not wrap the post hoc sentences (each ran
metres off the page: overfull boxes) and its caption printed "Table 1" twice.
pdflatex comes from Debian's ``texlive-latex-base``; without it the compile
is skipped and only the structure is checked.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from analysis.tables import make_tables
from tests.fixed_means import simulate_responses

DOCUMENT = r"""\documentclass{article}
\usepackage{longtable,array}
\begin{document}
\input{%s}
\end{document}
"""


@pytest.fixture(scope="module")
def tables(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("latex")
    data = root / "responses.csv"
    simulate_responses(seed=21, refined=14).to_csv(data, index=False)
    for experiment in ("unrefined", "refined"):
        make_tables(data, experiment, root)
    return root


@pytest.mark.parametrize(("n", "caption"), [(1, "experiment 1, unrefined"), (2, "experiment 2, refined")])
def test_the_table_is_well_formed_and_captioned_once(tables, n, caption):
    tex = (tables / f"table{n}.tex").read_text()
    assert re.findall(r"\\caption\{([^}]*)\}", tex) == [f"Main results of {caption}."]
    assert "Table" not in tex.split("\\caption")[1].split("}")[0]  # LaTeX numbers it, once
    assert tex.count("\\begin{longtable}") == tex.count("\\end{longtable}") == 1
    spec = re.search(r"\\begin\{longtable\}\{(.*)\}\n", tex).group(1)
    assert spec.count("p{") == 4 and "llll" not in tex  # every column wraps
    rows = [ln for ln in tex.splitlines() if ln.endswith("\\\\") and "&" in ln]
    md_rows = (tables / f"table{n}.md").read_text().splitlines()[4:]
    body = [ln for ln in rows if not ln.startswith("Variable")]
    assert len(body) == len([ln for ln in md_rows if ln.startswith("|")]) > 0
    for ln in rows:
        assert len(re.findall(r"(?<!\\)&", ln)) == 3, ln  # four cells, no unescaped & inside a cell
    depth = 0
    for ch in re.sub(r"\\[{}]", "", tex):
        depth += {"{": 1, "}": -1}.get(ch, 0)
        assert depth >= 0
    assert depth == 0


@pytest.mark.parametrize("n", [1, 2])
def test_pdflatex_typesets_it_without_overfull_lines(tables, tmp_path, n):
    if shutil.which("pdflatex") is None:
        pytest.skip("pdflatex not installed (apt-get install texlive-latex-base)")
    doc = tmp_path / "doc.tex"
    doc.write_text(DOCUMENT % (tables / f"table{n}.tex").as_posix())
    for _ in range(2):  # longtable settles its column widths on the second run
        proc = subprocess.run(
            ["pdflatex", "-interaction=nonstopmode", "-halt-on-error", doc.name],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 0, proc.stdout[-3000:]
    log = (tmp_path / "doc.log").read_text(errors="replace")
    assert "Overfull \\hbox" not in log, [ln for ln in log.splitlines() if "Overfull" in ln]
    assert "Rerun" not in log and (tmp_path / "doc.pdf").stat().st_size > 1000
