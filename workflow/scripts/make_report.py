"""results/report.html: the run's results on one page, Table 3 first (stereomatch.report)."""

from pathlib import Path

import pandas as pd
from job import run

from stereomatch import io, report


def text(path) -> str:
    return Path(path).read_text(encoding="utf-8")


def figures(paths, captions=None) -> str:
    return "\n".join(
        report.figure_html(Path(p).read_bytes(), (captions or {}).get(p) or Path(p).stem.replace("_", " "))
        for p in paths
    )


def main():
    i = snakemake.input
    scores = pd.read_csv(i.scores)
    scenes = sorted((scores["dataset"] + "/" + scores["scene"]).unique())
    combos = scores[["method", "cost"]].drop_duplicates()
    summary = (
        f"{len(scores)} disparity maps: {len(combos)} method x cost combinations on {len(scenes)} image pairs "
        f"({', '.join(scenes)}). Correlation with the ground truth is the paper's metric; the scores table "
        "(results/tables/scores.csv) also holds bad-δ, avgerr, rms, A90, density and seconds per map."
    )
    results = [
        report.Section("Table 3: correlation per method and cost", report.markdown_html(text(i.table3)), "table3"),
        report.Section("Scorecard against the paper", report.markdown_html(text(i.reproduction)), "scorecard"),
    ]
    more = []
    if getattr(i, "protocol", None):
        protocol = text(i.protocol[0])
        results.append(report.Section(
            "Held-out protocol (the shipped make bench-protocol run, not this run)",
            report.markdown_html(report.first_tables(protocol)), "protocol"))  # fmt: skip
        more.append(report.Section("Held-out protocol, every table", report.markdown_html(protocol), "protocol-all"))
    results.append(report.Section("Key figures", figures(i.key_figures), "figures"))
    more += [
        report.Section("The paper's conclusions on this run", report.markdown_html(text(i.claims)), "claims"),
        report.Section("Table 1: the data", report.markdown_html(text(i.table1)), "table1"),
        report.Section("Table 2: the costs compared", report.csv_html(text(i.table2)), "table2"),
        report.Section("The paper's figures", figures(i.paper_figures), "paper-figures"),
        report.Section(
            "Disparity maps",
            figures(i.grids, {g: str(Path(g).relative_to("results/figures/grids")) for g in i.grids}),
            "grids",
        ),  # fmt: skip
    ]
    page = report.page("stereomatch: results of this run", summary, results, more)
    with io.atomic_write(snakemake.output.html, "w") as fh:
        fh.write(page)


run(snakemake, main)
