"""The paper's Fig. 1 (left images), Fig. 6 (correlation ranges) and Fig. 7 (per-image accuracy)."""

import pandas as pd
from job import run
from save_figure import save_figure

from stereomatch import PAPER_COSTS, PAPER_METHODS, figures, io


def main():
    images = [
        (key, io.read_image(f"{folder}/im0.png"))
        for key, folder in zip(snakemake.params.scene_keys, snakemake.input.scenes)
    ]
    save_figure(figures.left_montage(images), snakemake.output.fig1)
    scores = pd.read_csv(snakemake.input.scores)
    costs = [c for c in PAPER_COSTS if c in set(scores["cost"])]
    methods = [m for m in PAPER_METHODS if m in set(scores["method"])]
    save_figure(figures.correlation_ranges(scores, methods, costs), snakemake.output.fig6)
    paper = scores[scores["method"].isin(methods) & scores["cost"].isin(costs)]  # the paper's design only
    save_figure(figures.accuracy_per_image(paper, "Fig. 7: accuracy of the paper's six algorithms on every image"),
                snakemake.output.fig7)  # fmt: skip


run(snakemake, main)
