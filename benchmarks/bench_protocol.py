#!/usr/bin/env python
"""The evaluation protocol end to end: tune on a split's tune side, test on its test side, beside
the peers, with paired bootstrap intervals.

    python benchmarks/bench_protocol.py [--splits q-to-0506 0506-to-q] [--no-pandora] [--only bm-sad,...]

For each split of ``config/protocol.yaml`` (default: both cross-dataset directions):

1. every combination below is tuned by :func:`stereomatch.tuning.tune` on the tune scenes only
   (``folds="none"``; each search starts from the untuned presets; evaluations are cached in
   ``benchmarks_out/protocol-cache/<split>.jsonl``, so a killed run resumes);
2. the chosen values run on every test scene, timed in-process after a warm-up
   (:func:`stereomatch.timing.timed_match`), as do the peers: cv2.StereoSGBM at OpenCV's sample
   settings with its own left-right check, uniqueness ratio and speckle filter, and CNES Pandora
   1.9 (its own virtual environment, built on first use) in two pipelines, census 5x5 + SGM and
   its documented full pipeline (:mod:`pandora_runner`), timed around ``pandora.run()``;
3. the paper's best combination per cost is the paper method with the lowest tune-side
   objective for that cost; it and the census/SGM combinations are compared with each peer.

Writes ``benchmarks/results/protocol.json`` (every per-scene record, the chosen values, the
scenes of each side), from which ``make docs`` renders ``benchmarks/results/protocol.md``, the
forest plot and the README's Results.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from stereomatch import io, metrics, protocol, tuning
from stereomatch.registry import PAPER_COSTS, PAPER_METHODS, protocol_combinations
from stereomatch.timing import timed_match

ROOT = Path(__file__).resolve().parents[1]
RUNNER = Path(__file__).resolve().with_name("pandora_runner.py")
OUT = ROOT / "benchmarks" / "results" / "protocol.json"
WORK = ROOT / "benchmarks_out"

PAPER = [(m, c) for c in PAPER_COSTS for m in PAPER_METHODS]
#: The combinations beyond the paper: the methods' protocol tags (registry.protocol_combinations),
#: as ``(method[+variant], cost)``.
BEYOND = [tuple(label.rsplit("-", 1)) for label in protocol_combinations()]
# crossbased is left out: with its CBCA passes and the mirrored run of its left-right check an
# evaluation of its tune space takes minutes per split.
#: Combinations with a step held fixed, labelled ``<method>+<variant>-<cost>``: the step's own
#: knobs keep their defaults, the method's are tuned as for the plain method.
VARIANTS = {"cbca": {"aggregation": "cbca"}}


def method_of(label: str) -> tuple[str, dict]:
    """``"sgm+cbca"`` -> ("sgm", {"aggregation": "cbca"}); a plain method name -> (name, {})."""
    method, _, variant = label.partition("+")
    return method, dict(VARIANTS[variant]) if variant else {}


PEERS = {"opencv_sgbm": ("opencv_sgbm", "native", {"mode": "sgbm"})}
PANDORA = {"pandora-census5-sgm": "census_sgm", "pandora-full": "full"}


def ensure_pandora(venv: Path) -> Path:
    python = venv / "bin" / "python"
    if not python.exists():
        print(f"building {venv} (pip install pandora[sgm] rasterio) ...", flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "--quiet", "pandora[sgm]", "rasterio"], check=True)
    return python


def run_pandora(python: Path, scenes, pipeline: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        jobs = []
        for i, s in enumerate(scenes):
            for side, img in (("l", s.left), ("r", s.right)):
                io.write_png(tmp / f"{i}_{side}.png", np.clip(np.rint(img), 0, 255).astype(np.uint8))
            jobs.append(dict(name=str(i), left=str(tmp / f"{i}_l.png"), right=str(tmp / f"{i}_r.png"), ndisp=s.ndisp))
        (tmp / "jobs.json").write_text(json.dumps(jobs))
        p = subprocess.run([str(python), str(RUNNER), str(tmp / "jobs.json"), str(tmp / "out"), pipeline],
                           capture_output=True, text=True)  # fmt: skip
        if p.returncode:
            raise RuntimeError(f"pandora failed: {p.stderr.strip().splitlines()[-1] if p.stderr else p.returncode}")
        secs = {r["name"]: r["seconds"] for r in map(json.loads, p.stdout.strip().splitlines())}
        return {scenes[int(k)].name: (np.load(tmp / "out" / f"{k}.npy"), v) for k, v in secs.items()}


def record(label, scene, disp, seconds, **extra):
    e = metrics.evaluate(disp, scene.gt, scene.nonocc)
    return dict(label=label, scene=scene.name, bad2=e["bad2_nonocc"], corr=e["corr"], density=e["density_all"],
                seconds=seconds, **extra)  # fmt: skip


def _progress(label):
    last = [0.0]

    def report(done, planned, elapsed):
        if elapsed - last[0] >= 30:
            last[0] = elapsed
            print(f"  {label}: {done} of at most {planned} evaluations, {elapsed:.0f} s", flush=True)

    return report


def run_split(doc, name, combos, pandora_python, cache_dir, peers=True, reuse=None):
    sp = protocol.split(doc, name)
    tune_scenes = protocol.load_scenes(sp.tune, WORK / "scenes")
    test_scenes = protocol.load_scenes(sp.test, WORK / "scenes")
    print(f"## {name}: tune {len(tune_scenes)} scenes, test {len(test_scenes)}", flush=True)
    records, chosen, objective = [], {}, {}
    for m, c in combos:
        t0 = time.perf_counter()
        method, fixed = method_of(m)
        if reuse is not None:  # another combination's tune-side choice (still never the test side's)
            values = dict(reuse[f"{reuse['_from']}-{c}"])
            if "paths" in values:  # MGM takes at most 8 directions
                values["paths"] = min(values["paths"], 8)
            r = tuning.TuneResult(method, c, {}, {}, values, [], [], float("nan"), float("nan"), 0)
        else:
            r = tuning.tune(method, c, tune_scenes, folds="none", cache=cache_dir / f"{name}.jsonl", fixed=fixed,
                            progress=_progress(f"{m}-{c}"))  # fmt: skip
        chosen[f"{m}-{c}"], objective[f"{m}-{c}"] = {**fixed, **r.chosen}, r.objective_chosen
        for s in test_scenes:
            d, sec = timed_match(s.left, s.right, method=method, cost=c, ndisp=s.ndisp, **fixed, **r.chosen)
            records.append(record(f"{m}-{c}", s, d, sec))
        mean = np.mean([x["bad2"] for x in records if x["label"] == f"{m}-{c}"])
        print(f"  {m}-{c}: chosen {r.chosen} (tune {r.objective_chosen:.2f} %), test {mean:.2f} % "
              f"[{time.perf_counter() - t0:.0f} s]", flush=True)  # fmt: skip
    for label, (m, c, opts) in (PEERS if peers else {}).items():
        for s in test_scenes:
            d, sec = timed_match(s.left, s.right, method=m, cost=c, ndisp=s.ndisp, **opts)
            records.append(record(label, s, d, sec))
    if pandora_python is not None:
        for label, pipeline in PANDORA.items():
            for sname, (d, sec) in run_pandora(pandora_python, test_scenes, pipeline).items():
                records.append(record(label, next(s for s in test_scenes if s.name == sname), d, sec))
    best = {}
    for c in PAPER_COSTS:
        cands = {k: v for k, v in objective.items() if k.endswith(f"-{c}") and k.split("-")[0] in PAPER_METHODS}
        if cands:
            best[c] = min(cands, key=cands.get)
    return dict(name=name, description=sp.description, tune=[r.key for r in sp.tune], test=[r.key for r in sp.test],
                chosen=chosen, tune_objective=objective, best_paper_per_cost=best, records=records)  # fmt: skip


def choose_defaults(doc, names, combos, cache_dir, out):
    """The shipped defaults' choice: every combination tuned on every scene of the splits (both
    sides; no test side is left, so these values are never scored here), reusing the splits'
    cached evaluations (a key holds the scene's digest, so they are the same evaluations)."""
    refs = {}
    for name in names:
        sp = protocol.split(doc, name)
        refs.update({r.key: r for r in sp.tune + sp.test})
    scenes = protocol.load_scenes(list(refs.values()), WORK / "scenes")
    cache = cache_dir / "all.jsonl"
    with open(cache, "a") as fh:  # the splits' evaluations, once
        for name in names:
            part = cache_dir / f"{name}.jsonl"
            if part.exists() and not (cache_dir / f".merged-{name}").exists():
                fh.write(part.read_text())
                (cache_dir / f".merged-{name}").touch()
    chosen = {}
    for m, c in combos:
        method, fixed = method_of(m)
        r = tuning.tune(method, c, scenes, folds="none", cache=cache, fixed=fixed,
                        progress=_progress(f"{m}-{c} (all)"))  # fmt: skip
        chosen[f"{m}-{c}"] = dict(chosen=r.chosen, objective=r.objective_chosen, start=r.start)
        print(f"  {m}-{c}: chosen on all {len(scenes)} scenes {r.chosen} ({r.objective_chosen:.2f} %, in-sample)",
              flush=True)  # fmt: skip
    if out.exists():  # a run of some combinations keeps the others' earlier choices
        earlier = json.loads(out.read_text())
        if earlier.get("scenes") == list(refs):
            chosen = {**earlier["combos"], **chosen}
    with io.atomic_write(out, "w") as fh:
        json.dump(dict(scenes=list(refs), combos=chosen), fh, indent=1, default=list)
    print(f"wrote {out}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--protocol", type=Path, default=ROOT / "config" / "protocol.yaml")
    ap.add_argument("--splits", nargs="+", default=["q-to-0506", "0506-to-q"])
    ap.add_argument("--only", default="", help="comma list of method-cost (default: the paper's 18 and census/SGM)")
    ap.add_argument("--no-pandora", action="store_true")
    ap.add_argument("--pandora-venv", type=Path, default=WORK / "pandora-venv")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument(
        "--reuse-chosen",
        metavar="METHOD",
        help="with --merge: run with METHOD's tune-side choice for the same cost instead of tuning",
    )
    ap.add_argument(
        "--retime",
        action="store_true",
        help="re-time the --only combinations on the test sides of an existing --out file (a quiet machine)",
    )
    ap.add_argument(
        "--merge",
        action="store_true",
        help="add the --only combinations to an existing --out file, replacing their earlier records (no peers; "
        "marked as a later run)",
    )
    ap.add_argument(
        "--defaults",
        action="store_true",
        help="instead: choose the shipped defaults on every scene of the splits (defaults-all.json)",
    )
    args = ap.parse_args(argv)
    doc = protocol.load(args.protocol)
    for name in args.splits:
        protocol.split(doc, name)  # every split checked before any work
    combos = [tuple(x.split("-")) for x in args.only.split(",") if x] or PAPER + BEYOND
    for m, _ in combos:
        if m.partition("+")[2] and m.partition("+")[2] not in VARIANTS:
            ap.error(f"unknown variant in {m!r}; variants: {sorted(VARIANTS)}")
    pandora = (
        None if args.no_pandora or args.defaults or args.merge or args.retime else ensure_pandora(args.pandora_venv)
    )
    cache_dir = WORK / "protocol-cache"
    cache_dir.mkdir(parents=True, exist_ok=True)
    if args.defaults:
        return choose_defaults(doc, args.splits, combos, cache_dir, args.out.with_name("defaults-all.json"))
    if args.retime:  # the seconds of a run that shared the machine, measured again alone
        result = json.loads(args.out.read_text())
        labels = {f"{m}-{c}" for m, c in combos}
        for split in result["splits"]:
            if split["name"] not in args.splits:
                continue
            scenes = {s.name: s for s in protocol.load_scenes(protocol.split(doc, split["name"]).test, WORK / "scenes")}
            for r in split["records"]:
                if r["label"] in labels:
                    m, c = r["label"].split("-")
                    s = scenes[r["scene"]]
                    _, r["seconds"] = timed_match(s.left, s.right, method=method_of(m)[0], cost=c, ndisp=s.ndisp,
                                                  **split["chosen"][r["label"]])  # fmt: skip
                    r["retimed"] = True
            print(f"  {split['name']}: re-timed {sorted(labels)}", flush=True)
        with io.atomic_write(args.out, "w") as fh:
            json.dump(result, fh, indent=1, default=list)
        return None
    if args.merge:  # combinations added (or run again) after the main run: their records say so
        result = json.loads(args.out.read_text())
        labels = {f"{m}-{c}" for m, c in combos}
        for split in result["splits"]:
            if split["name"] not in args.splits:
                continue
            split["records"] = [r for r in split["records"] if r["label"] not in labels]  # replaced, not doubled
            reuse = dict(split["chosen"], _from=args.reuse_chosen) if args.reuse_chosen else None
            extra = run_split(doc, split["name"], combos, None, cache_dir, peers=False, reuse=reuse)
            for r in extra["records"]:
                r["later_run"] = True
            split["records"] += extra["records"]
            split["chosen"].update(extra["chosen"])
            split["tune_objective"].update(extra["tune_objective"])
        with io.atomic_write(args.out, "w") as fh:
            json.dump(result, fh, indent=1, default=list)
        print(f"merged {args.only} into {args.out}")
        return None
    result = dict(
        machine=dict(cpu_count=os.cpu_count(), platform=platform.platform(), python=platform.python_version(),
                     opencv=cv2.__version__, opencv_threads=cv2.getNumThreads(),
                     numba_threads=int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1))),
        splits=[run_split(doc, n, combos, pandora, cache_dir) for n in args.splits],
    )  # fmt: skip
    with io.atomic_write(args.out, "w") as fh:
        json.dump(result, fh, indent=1, default=list)
    print(f"wrote {args.out}; render it with: make docs")


if __name__ == "__main__":
    main()
