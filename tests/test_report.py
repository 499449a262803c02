"""stereomatch.report: the page's pieces (the whole page in a browser: tests/test_workflow.py)."""

import base64
import re

import cv2
import numpy as np
import pytest

from stereomatch import report


def _png() -> bytes:
    ok, buf = cv2.imencode(".png", np.full((4, 6, 3), 200, np.uint8))
    assert ok
    return buf.tobytes()


def test_figure_embeds_the_png_bytes_unchanged_and_escapes_the_caption():
    png = _png()
    out = report.figure_html(png, "a <b> & c")
    data = re.search(r"base64,([A-Za-z0-9+/=]+)'", out).group(1)
    assert base64.b64decode(data) == png
    assert "a &lt;b&gt; &amp; c" in out and "<b>" not in out


def test_figure_refuses_what_is_not_a_png():
    with pytest.raises(ValueError, match="'x': not a PNG file"):
        report.figure_html(b"GIF89a....", "x")


def test_markdown_tables_and_demoted_headings():
    out = report.markdown_html("# Top\n\n## Sub\n\n| a | b |\n|---|---|\n| 1 | <x> |\n")
    assert "<h3>Top</h3>" in out and "<h4>Sub</h4>" in out
    assert "<table>" in out and "<td>1</td>" in out and "&lt;x&gt;" in out  # raw HTML is not passed through


def test_first_tables_keeps_each_sections_headline_table_only():
    doc = (
        "# All\n\n### one\n\nintro\n\n| x |\n|---|\n| 1 |\n\nnotes\n\n| y |\n|---|\n| 2 |\n\n"
        "### two\n\n| z |\n|---|\n| 3 |\n"
    )
    out = report.first_tables(doc)
    assert "| 1 |" in out and "| 3 |" in out and "| 2 |" not in out and "notes" not in out and "# All" not in out


def test_csv_table_rounds_floats_and_keeps_integers_and_text():
    out = report.csv_html("method,n,corr\nbm,18,0.123456\n")
    assert "<th>corr</th>" in out and "<td>18</td>" in out and "<td>0.123</td>" in out and "<td>bm</td>" in out


def test_page_puts_the_results_first_and_is_deterministic():
    a = report.Section("Table 3", "<p>t3</p>", "table3")
    b = report.Section("Claims", "<p>c</p>", "claims")
    page = report.page("T", "summary", [a], [b])
    assert page.index("id='results'") < page.index("t3") < page.index("<section><h2 id='claims'>")
    assert page == report.page("T", "summary", [a], [b])
    assert "href='#table3'" in page and "href='#claims'" in page


@pytest.mark.parametrize("more", [[report.Section("x", "", "table3")], [report.Section("x", "", "results")]])
def test_page_refuses_clashing_anchors(more):
    with pytest.raises(ValueError, match="anchors must be unique"):
        report.page("T", "s", [report.Section("Table 3", "", "table3")], more)
