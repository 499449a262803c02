#!/usr/bin/env python
"""Ablations on the protocol's test sides: one step added to a combination's chain, alone.

    python benchmarks/bench_ablation.py [--splits ...] [--labels sgm-census,bp-census] [--steps planefit]

For each split of ``config/protocol.yaml``, each combination runs at the values chosen on the
split's tune side (``benchmarks/results/protocol.json``) on every *test* scene twice: with its
chain as chosen, and with the step inserted right after ``lr_check`` (the step's own options at
their defaults, which no real test scene shaped). Each map is scored by the project's one hole
rule (:func:`stereomatch.metrics.evaluate`). Writes ``benchmarks/results/ablation.json``;
``make docs`` renders its table into ``benchmarks/results/protocol.md``, with the paired
difference's bootstrap interval over scene families and its sign-flip p-value.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

from stereomatch import match, metrics, protocol
from stereomatch.registry import check_options

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "ablation.json"
WORK = ROOT / "benchmarks_out"
LABELS = ("sgm-census", "bp-census")
METRICS = ("bad0.5_nonocc", "bad1_nonocc", "bad2_nonocc", "bad4_nonocc", "avgerr_nonocc")


def with_step(chain, step: str) -> list[str]:
    chain = list(chain)
    at = chain.index("lr_check") + 1 if "lr_check" in chain else 0
    return chain[:at] + [step] + chain[at:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--protocol", default=str(ROOT / "config" / "protocol.yaml"))
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results" / "protocol.json"))
    ap.add_argument("--splits", nargs="+", default=None)
    ap.add_argument("--labels", default=",".join(LABELS))
    ap.add_argument("--steps", default="planefit")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    doc = protocol.load(args.protocol)
    chosen = {s["name"]: s["chosen"] for s in json.loads(Path(args.results).read_text())["splits"]}
    out = dict(metrics=list(METRICS), splits=[])
    for name in args.splits or protocol.splits(doc):
        scenes = protocol.load_scenes(protocol.split(doc, name).test, WORK / "scenes")
        records = []
        for label in args.labels.split(","):
            method, cost = label.rsplit("-", 1)
            values = dict(chosen[name][label])
            with warnings.catch_warnings():  # protocol.json keeps the legacy option spellings
                warnings.simplefilter("ignore", FutureWarning)
                base = values.get("refine") or check_options(method, values, cost=cost)["refine"]
                variants = {"as chosen": list(base)}
                variants.update({f"+ {step}": with_step(base, step) for step in args.steps.split(",")})
                for variant, chain in variants.items():
                    for s in scenes:
                        opts = dict(values, refine=chain)
                        ev = metrics.evaluate(match(s.left, s.right, method=method, cost=cost, ndisp=s.ndisp, **opts),
                                              s.gt, s.nonocc)  # fmt: skip
                        records.append(dict(label=label, variant=variant, chain=chain, scene=s.name,
                                            **{k: ev[k] for k in METRICS}))  # fmt: skip
                    mean = sum(r["bad2_nonocc"] for r in records if r["label"] == label and r["variant"] == variant)
                    print(f"{name} {label} {variant}: mean bad-2 {mean / len(scenes):.2f}", flush=True)
        out["splits"].append(dict(name=name, records=records))
    Path(args.out).write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
