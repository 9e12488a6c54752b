"""Small HTML and Markdown builders for the report (no template engine needed).

A report is a list of sections; each section is a list of blocks
(paragraph, table, image, preformatted text, a list).  The same blocks
render to one self-contained HTML file (images inlined as data URIs) and to
Markdown (images copied next to it).
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Block:
    kind: str  # "p" | "table" | "img" | "pre" | "details" | "ul" | "note"
    text: str = ""
    rows: list[list[str]] = field(default_factory=list)  # table: first row is the header
    path: Path | None = None  # img
    half: bool = False  # img: half the page width (two side by side)
    items: list[str] = field(default_factory=list)  # ul
    links: dict[int, list[str]] = field(default_factory=dict)  # table: column -> href per body row


@dataclass
class Section:
    title: str
    anchor: str
    blocks: list[Block] = field(default_factory=list)

    def p(self, text: str) -> None:
        self.blocks.append(Block("p", text))

    def note(self, text: str) -> None:
        self.blocks.append(Block("note", text))

    def table(self, rows: Sequence[Sequence[object]], links: dict[int, list[str]] | None = None) -> None:
        self.blocks.append(Block("table", rows=[[str(c) for c in r] for r in rows], links=links or {}))

    def img(self, path: Path, caption: str, half: bool = False) -> None:
        self.blocks.append(Block("img", caption, path=path, half=half))

    def pre(self, text: str) -> None:
        self.blocks.append(Block("pre", text))

    def details(self, summary: str, text: str) -> None:
        """Preformatted text folded under a one-line summary (HTML) / a code block (Markdown)."""
        self.blocks.append(Block("details", f"{summary}\n{text}"))

    def ul(self, items: Sequence[str]) -> None:
        self.blocks.append(Block("ul", items=list(items)))


CSS = """
body{font-family:-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.7em;margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:1em 0;font-size:.92em}
th,td{border:1px solid #bbb;padding:.3em .6em;text-align:left;vertical-align:top}
th{background:#eef}tr:nth-child(even) td{background:#fafafa}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}
figure.half{display:inline-block;width:49%;margin:.5em 0;vertical-align:top}
td.f{white-space:nowrap}
figcaption{font-size:.9em;color:#555}
summary{cursor:pointer;color:#225}pre{background:#f6f6f6;padding:.8em;overflow-x:auto;font-size:.85em}
.note{background:#fff6d6;border-left:4px solid #e0b000;padding:.6em 1em}
nav a{margin-right:1em}
"""


def _data_uri(path: Path) -> str:
    mime = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg"}.get(path.suffix, "image/png")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode()}"


def _cell(text: str, href: str | None) -> str:
    inner = html.escape(text)
    return f'<a href="{html.escape(href)}">{inner}</a>' if href else inner


def render_html(title: str, subtitle: str, sections: Sequence[Section]) -> str:
    """One self-contained HTML page."""
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1><p>{html.escape(subtitle)}</p>",
        "<nav>" + "".join(f'<a href="#{s.anchor}">{html.escape(s.title)}</a>' for s in sections) + "</nav>",
    ]
    for s in sections:
        out.append(f'<h2 id="{s.anchor}">{html.escape(s.title)}</h2>')
        for b in s.blocks:
            if b.kind == "p":
                out.append(f"<p>{html.escape(b.text)}</p>")
            elif b.kind == "note":
                out.append(f'<p class="note">{html.escape(b.text)}</p>')
            elif b.kind == "pre":
                out.append(f"<pre>{html.escape(b.text)}</pre>")
            elif b.kind == "details":
                summary, _, body = b.text.partition("\n")
                out.append(
                    f"<details><summary>{html.escape(summary)}</summary><pre>{html.escape(body)}</pre></details>"
                )
            elif b.kind == "ul":
                out.append("<ul>" + "".join(f"<li>{html.escape(i)}</li>" for i in b.items) + "</ul>")
            elif b.kind == "img" and b.path is not None and b.path.is_file():
                cls = ' class="half"' if b.half else ""
                out.append(
                    f'<figure{cls}><img src="{_data_uri(b.path)}" alt="{html.escape(b.text)}">'
                    f"<figcaption>{html.escape(b.text)}</figcaption></figure>"
                )
            elif b.kind == "table" and b.rows:
                head, *body = b.rows
                rows = ["<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
                for i, r in enumerate(body):
                    cells = [_cell(c, b.links.get(j, [None] * len(body))[i]) for j, c in enumerate(r)]
                    tds = [
                        f'<td class="f">{c}</td>' if c.startswith("F(") else f"<td>{c}</td>" for c in cells
                    ]
                    rows.append("<tr>" + "".join(tds) + "</tr>")
                out.append("<table>" + "".join(rows) + "</table>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(title: str, subtitle: str, sections: Sequence[Section], assets: dict[Path, str]) -> str:
    """Markdown; ``assets`` maps each image path to its name next to the .md file."""
    out = [f"# {title}", "", subtitle, ""]
    for s in sections:
        out += [f"## {s.title}", ""]
        for b in s.blocks:
            if b.kind in ("p", "note"):
                out += [("> " if b.kind == "note" else "") + b.text, ""]
            elif b.kind in ("pre", "details"):
                text = b.text.partition("\n")[2] if b.kind == "details" else b.text
                out += ["```", text.rstrip("\n"), "```", ""]
            elif b.kind == "ul":
                out += [f"- {i}" for i in b.items] + [""]
            elif b.kind == "img" and b.path is not None and b.path in assets:
                out += [f"![{b.text}]({assets[b.path]})", "", f"*{b.text}*", ""]
            elif b.kind == "table" and b.rows:
                head, *body = b.rows
                out.append("| " + " | ".join(_md_escape(h) for h in head) + " |")
                out.append("|" + "---|" * len(head))
                for i, r in enumerate(body):
                    cells = []
                    for j, c in enumerate(r):
                        href = b.links.get(j, [None] * len(body))[i]
                        cells.append(f"[{_md_escape(c)}]({href})" if href else _md_escape(c))
                    out.append("| " + " | ".join(cells) + " |")
                out.append("")
    return "\n".join(out) + "\n"
