"""The run's HTML report: one self-contained page that opens on the results.

``snakemake --report`` opens on Snakemake's own landing page, where no result shows before a
click. This page puts them first: Table 3, the scorecard against the paper, the held-out
protocol's table and the key figures, then everything else (claims, the other tables, the
paper's figures, the disparity grids). No script, no external file: figures are embedded as
PNG data, so the page can be mailed or archived alone, and the same inputs give the same bytes.

The tables arrive as the Markdown the pipeline writes (``results/tables/table3.md`` …), turned
into HTML by markdown-it-py (a dependency of the workflow extra, like the plotting stack).
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["Section", "markdown_html", "first_tables", "csv_html", "figure_html", "page", "RESULTS_ID"]

#: The id of the block that must be in view when the page opens (tests/test_workflow.py).
RESULTS_ID = "results"

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 0 auto; max-width: 72rem; padding: 1rem 2rem; color: #222; }
h1 { margin: 0.2rem 0 0.4rem; font-size: 1.6rem; }
h2 { border-bottom: 2px solid #ccc; padding-bottom: 0.2rem; margin-top: 2rem; }
nav a { margin-right: 1rem; }
table { border-collapse: collapse; margin: 0.6rem 0; font-size: 0.9rem; display: block; overflow-x: auto; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.5rem; text-align: right; }
th:first-child, td:first-child { text-align: left; }
figure { margin: 1rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.9rem; color: #555; }
.note { color: #555; font-size: 0.9rem; }
"""


@dataclass(frozen=True)
class Section:
    """One block of the page.

    Parameters
    ----------
    title : str
        Its heading (plain text).
    body : str
        Its content, already HTML (from :func:`markdown_html`, :func:`csv_html`,
        :func:`figure_html`).
    anchor : str
        The id of its heading, for the page's table of contents.
    """

    title: str
    body: str
    anchor: str


def markdown_html(text: str, demote: int = 2) -> str:
    """HTML of a Markdown document (CommonMark with pipe tables), its headings moved ``demote``
    levels down (a ``#`` heading of a results file sits under the page's ``<h2>``).

    Examples
    --------
    >>> print(markdown_html("# T\\n\\n| a | b |\\n|---|---|\\n| 1 | 2 |", demote=2).splitlines()[0])
    <h3>T</h3>
    """
    from markdown_it import MarkdownIt

    shifted = re.sub(r"^(#{1,6}) ", lambda m: "#" * min(6, len(m.group(1)) + demote) + " ", text, flags=re.M)
    return MarkdownIt("commonmark", {"html": False}).enable("table").render(shifted)


def first_tables(text: str) -> str:
    r"""Of a Markdown document in ``### `` sections, each section's heading, the paragraphs
    before its first table and that table (the protocol's headline table per split).

    Examples
    --------
    >>> doc = "# R\n\n### a\n\nintro\n\n| x |\n|---|\n| 1 |\n\nmore\n\n| y |\n|---|\n| 2 |\n"
    >>> print(first_tables(doc))
    ### a
    <BLANKLINE>
    intro
    <BLANKLINE>
    | x |
    |---|
    | 1 |
    <BLANKLINE>
    """
    out = []
    for part in re.split(r"^(?=### )", text, flags=re.M)[1:]:
        lines, seen = [], False
        for line in part.splitlines():
            is_row = line.startswith("|")
            if seen and not is_row:
                break
            seen |= is_row
            lines.append(line)
        out.append("\n".join(lines).rstrip() + "\n")
    return "\n".join(out)


def csv_html(text: str, digits: int = 3) -> str:
    """An HTML table of a CSV file's text; floats rounded to ``digits`` decimals."""
    import csv

    rows = list(csv.reader(text.splitlines()))
    if not rows:
        return "<p class='note'>(empty)</p>"

    def cell(v: str) -> str:
        try:
            f = float(v)
        except ValueError:
            return html.escape(v)
        return html.escape(v if f.is_integer() and "." not in v else f"{f:.{digits}f}")

    head = "".join(f"<th>{html.escape(h)}</th>" for h in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in r) + "</tr>" for r in rows[1:])
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def figure_html(png: bytes, caption: str) -> str:
    """A figure embedded as PNG data with its caption (plain text)."""
    if not png.startswith(b"\x89PNG\r\n\x1a\n"):
        raise ValueError(f"figure {caption!r}: not a PNG file")
    data = base64.b64encode(png).decode("ascii")
    text = html.escape(caption)
    return f"<figure><img alt='{text}' src='data:image/png;base64,{data}'><figcaption>{text}</figcaption></figure>"


def page(title: str, summary: str, results: Sequence[Section], more: Sequence[Section]) -> str:
    """The whole page: title, a one-paragraph summary, the results block (id
    :data:`RESULTS_ID`, first on the page) and the other sections, each in the contents line.

    Parameters
    ----------
    title, summary : str
        Plain text.
    results, more : sequence of Section
        The blocks in view on opening, and those below them.

    Returns
    -------
    str
        A complete HTML5 document.
    """
    anchors = [s.anchor for s in (*results, *more)]
    if len(set(anchors)) != len(anchors) or RESULTS_ID in anchors:
        raise ValueError(f"section anchors must be unique and not {RESULTS_ID!r}: {anchors}")
    nav = " ".join(f"<a href='#{html.escape(s.anchor)}'>{html.escape(s.title)}</a>" for s in (*results, *more))

    def block(s: Section) -> str:
        return f"<h2 id='{html.escape(s.anchor)}'>{html.escape(s.title)}</h2>\n{s.body}"

    parts = [
        "<!DOCTYPE html>",
        "<html lang='en'><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p class='note'>{html.escape(summary)}</p>",
        f"<nav>{nav}</nav>",
        f"<main><section id='{RESULTS_ID}'>",
        *(block(s) for s in results),
        "</section>",
        *(f"<section>{block(s)}</section>" for s in more),
        "</main></body></html>",
    ]
    return "\n".join(parts) + "\n"
