"""Scores of one scene x method, one JSON per cost: the paper's correlation, the Middlebury
metrics, runtime and max RSS."""

import csv
import json

from job import run

from stereomatch import io, metrics
from stereomatch.datasets.download import sha256_of


def score_one(pair, path, runtime_path, benchmark_path, out, cost):
    with open(runtime_path) as fh:
        runtime = json.load(fh)
    if runtime.get("sha256") and sha256_of(path) != runtime["sha256"]:
        raise ValueError(
            f"{path}: changed since it was written (sha256 differs from {runtime_path}); "
            f"rerun it: snakemake --forcerun match_{snakemake.params.method}"
        )
    disp = io.read_pfm(path)
    with open(benchmark_path) as fh:
        bench = next(csv.DictReader(fh, delimiter="\t"))
    w = snakemake.wildcards
    rss = runtime.get("max_rss_mb", float(bench["max_rss"]) if bench["max_rss"] != "NA" else None)
    row = metrics.score_row(
        disp,
        pair,
        runtime["seconds"],
        dataset=w.dataset,
        scene=w.scene,
        variant=snakemake.params.variant,
        method=snakemake.params.method,
        cost=cost,
        job_seconds=float(bench["s"]),
        max_rss_mb=rss,
    )
    with io.atomic_write(out, "w") as fh:
        json.dump(row, fh, indent=1, allow_nan=True)


def main():
    pair = io.read_preprocessed(snakemake.input.pair)
    i = snakemake.input
    for args in zip(i.maps, i.runtimes, i.benchmarks, snakemake.output.scores, snakemake.params.costs):
        score_one(pair, *args)


run(snakemake, main)
