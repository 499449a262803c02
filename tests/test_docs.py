"""Every generated table and figure source in README.md and docs/ matches its source file
(regenerate with `make docs`), and the option table exists once."""

import importlib.util
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("update_docs", REPO / "tools" / "update_docs.py")
update_docs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(update_docs)

RENDERED = update_docs.rendered()


@pytest.mark.parametrize("path", sorted(RENDERED), ids=lambda p: str(p.relative_to(REPO)))
def test_generated_file_is_current(path):
    assert path.exists() and path.read_text() == RENDERED[path], f"{path.relative_to(REPO)} is stale: run make docs"


def test_the_option_table_exists_once():
    option_rows = re.compile(r"^\| `window` \|", re.M)
    files = [p for p in [REPO / "README.md", REPO / "config" / "README.md", *sorted((REPO / "docs").glob("*.md"))]
             if option_rows.search(p.read_text())]  # fmt: skip
    assert files == [REPO / "docs" / "options.md"]


def test_readme_is_a_landing_page():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    for link in re.findall(r"\]\(((?:docs|benchmarks|config)/[^)#]+)", text):
        assert (REPO / link).exists(), link


def test_every_docs_page_says_what_it_holds_and_its_links_resolve():
    for page in sorted((REPO / "docs").glob("*.md")):
        text = page.read_text()
        assert "What you find here" in text.split("\n\n", 2)[1], page.name
        for link in re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", text):
            assert (page.parent / link).resolve().exists(), (page.name, link)


def test_the_runnable_library_example_runs():
    """docs/library.md's block marked runnable: the result object, validity, confidence, depth."""
    text = (REPO / "docs" / "library.md").read_text()
    _, _, rest = text.partition("runnable: `tests/test_docs.py` runs this block")
    assert rest, "the runnable block is marked in docs/library.md"
    block = re.search(r"```python\n(.*?)```", rest, re.S).group(1)
    exec(compile(block, "docs/library.md", "exec"), {})


def test_every_protocol_record_times_per_mp_and_gd_agree_with_its_seconds():
    """The published time per megapixel and per gigadisparity follow each record's seconds: one
    image size per scene (seconds / s-per-MP) and one per scene and ndisp (seconds / s-per-GD)
    across every record, re-timed or not (a re-timing once left them at the first run's)."""
    import json
    from collections import defaultdict

    doc = json.loads((REPO / "benchmarks" / "results" / "protocol.json").read_text())
    mp, gd = defaultdict(list), defaultdict(list)
    for split in doc["splits"]:
        for r in split["records"]:
            if r.get("seconds"):
                mp[r["scene"]].append(r["seconds"] / r["seconds_per_mp"])
                gd[r["scene"], r["ndisp"]].append(r["seconds"] / r["seconds_per_gd"])
    assert mp and gd
    for what in (mp, gd):
        off = {k: (min(v), max(v)) for k, v in what.items() if max(v) > min(v) * (1 + 1e-9)}
        assert not off, off


def test_stored_values_use_the_current_option_spellings():
    """Our combinations' values in the published results (what a user copies) take no deprecated
    spelling: each normalises without a warning (``bench_protocol.py --current-spellings``)."""
    import json
    import warnings

    from stereomatch.options import normalize_options

    results = REPO / "benchmarks" / "results"
    stored = [(lab, v) for split in json.loads((results / "protocol.json").read_text())["splits"]
              for lab, v in split["chosen"].items()]  # fmt: skip
    for lab, c in json.loads((results / "defaults-all.json").read_text())["combos"].items():
        stored += [(lab, c[k]) for k in ("chosen", "start") if k in c]
    assert len(stored) > 40
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)
        for lab, values in stored:
            normalize_options(lab.rsplit("-", 1)[0].partition("+")[0], values)
