#!/usr/bin/env python
"""Pipeline efficiency: a real-scene config through ``snakemake --cores N``, from scratch.

    python benchmarks/bench_pipeline.py [--scenes DIR] [--cores 2] [--copies K] [--workdir DIR]
                                        [--no-worker] [-- SNAKEMAKE ARGS]

Runs the paper's 6 methods x 3 costs on every MiddEval3-layout folder in ``--scenes`` (default
../shared/data/middlebury-q, the developers' copy of five Q scenes) through the ``local``
dataset, in a fresh working directory (default benchmarks_out/pipeline), and prints

* wall: the whole ``snakemake`` run (fetch, preprocess, match, score, tables, figures);
* Σ matcher: the sum of the timed ``match()`` calls (the runtime JSONs' ``seconds``);
* efficiency = Σ matcher / (wall x cores), the share of the machine spent matching;
* per-job fixed cost: the median over match jobs of (job wall from Snakemake's benchmark file
  minus its matcher seconds), and the jobs per rule with their summed wall.

``--copies K`` runs every scene K times under K names (Adirondack-1, ...; links to the same
folder): the work of a K-times larger set of real scenes of these sizes (15 Q scenes, 270 maps,
with the five here and K = 3), where the run's fixed costs (start, figures, tables) weigh less.

``make bench-pipeline`` runs it with the defaults.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data" / "middlebury-q"


def _idle_core_seconds(spans, cores) -> float:
    """Core-seconds with fewer than ``cores`` jobs running, between the first start and last end."""
    events = sorted([(t0, 1) for t0, _ in spans] + [(t1, -1) for _, t1 in spans])
    idle, running, last = 0.0, 0, events[0][0]
    for t, step in events:
        idle += max(0, cores - running) * (t - last)
        running += step
        last = t
    return idle


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=Path, default=SHARED)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--workdir", type=Path, default=ROOT / "benchmarks_out" / "pipeline")
    ap.add_argument("--no-worker", action="store_true", help="config worker: false (a fresh Python per job)")
    ap.add_argument("--copies", type=int, default=1, help="each scene K times, under K names")
    ap.add_argument("snakemake_args", nargs="*", help="extra arguments for snakemake (after --)")
    args = ap.parse_args(argv)
    names = sorted(p.name for p in args.scenes.iterdir() if (p / "im0.png").exists()) if args.scenes.is_dir() else []
    if not names:
        print(f"bench_pipeline: no MiddEval3-layout scenes in {args.scenes}", file=sys.stderr)
        return 2
    wd = args.workdir.resolve()
    shutil.rmtree(wd, ignore_errors=True)
    wd.mkdir(parents=True)
    scenes = args.scenes.resolve()
    if args.copies > 1:
        scenes = wd / "scenes"
        scenes.mkdir()
        names = [f"{n}-{k}" for k in range(1, args.copies + 1) for n in names]
        for name in names:
            (scenes / name).symlink_to(args.scenes.resolve() / name.rsplit("-", 1)[0], target_is_directory=True)
    cfg = {
        "scenes": [{"dataset": "local", "scene": n} for n in names],
        "methods": ["bm", "bmdp", "bp", "gf", "hog", "dwac"],
        "costs": ["sad", "mse", "ncc"],
        "download": {"base_urls": {"local": str(scenes)}},
        "figures": {"grid_scenes": [f"local/{names[0]}"]},
        "worker": not args.no_worker,
    }
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    cmd = [
        str(Path(sys.executable).with_name("snakemake")),
        "--snakefile", str(ROOT / "Snakefile"),
        "--directory", str(wd),
        "--configfile", str(wd / "config.yaml"),
        "--cores", str(args.cores),
        *args.snakemake_args,
    ]  # fmt: skip
    trace = wd / "job-trace.tsv"
    env = dict(os.environ, STEREOMATCH_JOB_TRACE=str(trace))
    start = time.time()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    end = time.time()
    wall = end - start
    if proc.returncode:
        print(proc.stdout[-4000:], proc.stderr[-4000:], file=sys.stderr)
        return proc.returncode

    matcher, fixed = 0.0, []
    for rt in sorted((wd / "results/disparity").rglob("*.json")):
        seconds = json.loads(rt.read_text())["seconds"]
        matcher += seconds
        bench = wd / "results/benchmarks" / rt.relative_to(wd / "results/disparity").with_suffix(".tsv")
        if bench.exists():
            with bench.open() as fh:
                fixed.append(float(next(csv.DictReader(fh, delimiter="\t"))["s"]) - seconds)
    per_rule = defaultdict(list)
    spans = []
    for line in trace.read_text().splitlines() if trace.exists() else []:
        rule, t0, t1 = line.split("\t")
        per_rule[rule.removeprefix("match_") if rule.startswith("match_") else rule].append(float(t1) - float(t0))
        spans.append((float(t0), float(t1)))
    n_maps = len(fixed)
    print(f"scenes: {len(names)} ({', '.join(names)}), maps: {n_maps}, cores: {args.cores}")
    print(f"wall: {wall:.1f} s")
    print(f"sum of matcher seconds: {matcher:.1f} s")
    print(f"efficiency: {matcher / (wall * args.cores):.2f}")
    if fixed:
        print(
            f"per match job fixed cost (job wall - matcher): median {statistics.median(fixed):.3f} s, "
            f"min {min(fixed):.3f} s, max {max(fixed):.3f} s"
        )
    if spans:
        idle = _idle_core_seconds(spans, args.cores)
        print(
            f"jobs: {len(spans)}, their summed wall {sum(t1 - t0 for t0, t1 in spans):.1f} s; "
            f"before the first job {min(t0 for t0, _ in spans) - start:.1f} s, "
            f"after the last {end - max(t1 for _, t1 in spans):.1f} s; "
            f"idle core-s between them {idle:.1f}"
        )
        print("per rule (jobs, summed job wall): " + ", ".join(
            f"{k} {len(v)} {sum(v):.1f} s" for k, v in sorted(per_rule.items(), key=lambda kv: -sum(kv[1]))
        ))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
