#!/usr/bin/env python
"""Confidence on the protocol's test sides: sparsification curves and their AUC per measure.

    python benchmarks/bench_confidence.py [--splits q-to-0506 0506-to-q] [--labels sgm-census,...]

For each split of ``config/protocol.yaml`` and each combination, the values chosen on the split's
tune side (``benchmarks/results/protocol.json``, ``chosen``) run on every *test* scene through
:func:`stereomatch.match_result` with ``confidence=True``. Each confidence measure
(left-right agreement, peak ratio, their product) ranks the non-occluded pixels; the
sparsification curve is the bad-2 rate (and the average error) of the kept share, from 5 % to
100 % of the pixels, and the oracle's ranks them by their true error. No choice here saw a test
scene: the measures have no parameter, the combinations' values are the tune side's.

Maps are scored with the project's one hole rule (:func:`stereomatch.metrics.densify`); a hole's
confidence is 0, so it is kept last. Writes ``benchmarks/results/confidence.json``; ``make docs``
renders its table into ``benchmarks/results/protocol.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from stereomatch import confidence, match_result, metrics, protocol

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "confidence.json"
WORK = ROOT / "benchmarks_out"
#: The combinations measured: the recommended one, its runner-up and two of another kind.
LABELS = ("sgm-census", "bp-census", "sgm-adcensus", "bmdp-census")
MEASURES = ("lr", "pkrn", "combined")


def measures(r) -> dict[str, np.ndarray]:
    return {"lr": r.confidence_parts["lr"], "pkrn": r.confidence_parts["pkrn"], "combined": r.confidence}


def scene_record(label: str, s, values: dict) -> dict:
    method, cost = label.rsplit("-", 1)
    t0 = time.perf_counter()
    r = match_result(s.left, s.right, method=method, cost=cost, ndisp=s.ndisp, confidence=True, **values)
    seconds = time.perf_counter() - t0
    err = np.abs(metrics.densify(r.disparity) - s.gt)
    mask = s.nonocc & np.isfinite(s.gt)
    rec = dict(label=label, scene=s.name, seconds=seconds)
    for name, conf in measures(r).items():
        bad = sparsification(100.0 * (err > 2.0), conf, mask)
        avg = sparsification(err, conf, mask)
        rec[name] = dict(bad2=bad, avgerr=avg)
    return rec


def sparsification(error, conf, mask):
    s = confidence.sparsification(error, conf, mask)
    return {k: s[k] for k in ("curve", "oracle", "auc", "oracle_auc", "n")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--protocol", default=str(ROOT / "config" / "protocol.yaml"))
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results" / "protocol.json"),
                    help="the protocol run whose tune-side choices are used")  # fmt: skip
    ap.add_argument("--splits", nargs="+", default=None)
    ap.add_argument("--labels", default=",".join(LABELS))
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    doc = protocol.load(args.protocol)
    chosen = {s["name"]: s["chosen"] for s in json.loads(Path(args.results).read_text())["splits"]}
    out = dict(machine=dict(python=platform.python_version(), cpu_count=__import__("os").cpu_count()),
               densities=list(confidence.DENSITIES), measures=list(MEASURES), splits=[])  # fmt: skip
    for name in args.splits or protocol.splits(doc):
        sp = protocol.split(doc, name)
        scenes = protocol.load_scenes(sp.test, WORK / "scenes")
        records = []
        for label in args.labels.split(","):
            values = chosen[name][label]
            with warnings.catch_warnings():  # protocol.json keeps the legacy option spellings
                warnings.simplefilter("ignore", FutureWarning)
                for s in scenes:
                    records.append(scene_record(label, s, values))
            mean = {m: np.mean([r[m]["bad2"]["auc"] for r in records if r["label"] == label]) for m in MEASURES}
            print(f"{name} {label}: bad-2 AUC " + ", ".join(f"{m} {v:.2f}" for m, v in mean.items()), flush=True)
        out["splits"].append(dict(name=name, test=[r.key for r in sp.test], records=records))
    Path(args.out).write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
