#!/usr/bin/env python
"""Ablations on the protocol's test sides: one step added to a combination's chain, alone.

    python benchmarks/bench_ablation.py [--splits ...] [--labels sgm-census,bp-census]
                                        [--variants +planefit,-speckle,chain=lr_check+fill]

For each split of ``config/protocol.yaml``, each combination runs at the values chosen on the
split's tune side (``benchmarks/results/protocol.json``) on every *test* scene: with its chain as
chosen, and once per variant: ``+step`` inserts the step right after ``lr_check`` (the step's own
options at their defaults, which no real test scene shaped), ``-step`` removes it (each
refinement step off, one at a time), ``chain=a+b+...`` replaces the chain (``chain=sgm``: the
semi-global methods' own chain, given to a paper method), ``<option>=<value>`` one option of the
method or its steps set otherwise, the same chain (``selection=equiangular``: another sub-pixel
fit; ``view_propagation=false``; the value read as YAML). The defaults run every one of these
(:data:`LABELS`, :data:`VARIANTS`). Each map is scored by the project's one hole rule
(:func:`stereomatch.metrics.evaluate`).

With ``--colour`` it adds colour against gray (:data:`COLOUR_LABELS`, or ``--colour-labels``;
PatchMatch's variants: its own cost and weights on the colour views, and ``colour+lab`` its
weights in CIELab): the same tune-side values
with AD-Census's AD over RGB (``adcensus.colour``) and the cross arms bounded on RGB
(``cbca.colour``), as Mei et al. and Zhang et al. define them; ``colour+vote`` bounds the voting
step's regions on RGB too (``vote.colour``).

With ``--pandora-check`` it adds the cross-implementation check: SGM configured as Pandora's
census 5x5 + SGM (P1 8, P2 32 in census bits, constant P2, 8 paths, integer winner, no
refinement) beside Pandora's own run of that pipeline on the same test scenes (its records in
protocol.json): the two implementations should agree closely.

With ``--side tune`` the same runs go on each split's *tune* scenes instead (in-sample: the
protocol's rule for choosing a default between two variants; ``ablation-tune.json``).

Writes ``benchmarks/results/ablation.json`` (``--merge``: replacing only the rows run); ``make
docs`` renders its table into ``benchmarks/results/protocol.md``, with the paired difference's
bootstrap interval over scene families and its sign-flip p-value.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import yaml

from stereomatch import match, metrics, protocol
from stereomatch.registry import check_options

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "ablation.json"
OUT_TUNE = ROOT / "benchmarks" / "results" / "ablation-tune.json"
WORK = ROOT / "benchmarks_out"
LABELS = ("sgm-census", "bp-census")
METRICS = ("bad0.5_nonocc", "bad1_nonocc", "bad2_nonocc", "bad4_nonocc", "avgerr_nonocc")
#: label -> the variants run by default.
VARIANTS = {
    "sgm-census": ("+planefit", "-lr_check", "-speckle", "-vote", "-fill", "-median"),
    "bp-census": ("+planefit",),
}
#: The paper's methods, each at its best cost's tune-side values, with the semi-global chain.
PAPER_WITH_CHAIN = ("bm", "bmdp", "bp", "gf", "hog", "dwac")
#: The combinations whose cost or aggregation reads colour, run gray (as chosen) and in colour.
COLOUR_LABELS = ("sgm-adcensus", "sgm+cbca-census")
#: Their colour variants (default: colour, colour+vote); PatchMatch's cost and weights read the
#: colour views themselves, ``colour+lab`` its weights in CIELab.
COLOUR_VARIANTS = {"patchmatch-native": ("colour", "colour+lab")}
#: SGM as Pandora 1.9's census 5x5 + SGM (its libSGM defaults), no refinement.
AS_PANDORA = {"census.window": (5, 5), "P1": 8.0, "P2": 32.0, "p2_adapt": False, "paths": 8, "subpixel": False,
              "refine": ()}  # fmt: skip


def with_step(chain, step: str) -> list[str]:
    chain = list(chain)
    at = chain.index("lr_check") + 1 if "lr_check" in chain else 0
    return chain[:at] + [step] + chain[at:]


def variant_chain(base, variant: str) -> list[str]:
    """The chain of ``variant`` (``+step``, ``-step`` or ``chain=a+b``) from ``base``."""
    from stereomatch.methods.semiglobal import REFINE

    if variant.startswith("+"):
        return with_step(base, variant[1:])
    if variant.startswith("-"):
        if variant[1:] not in base:
            raise SystemExit(f"variant {variant!r}: {variant[1:]!r} is not in the chain {list(base)}")
        return [x for x in base if x != variant[1:]]
    if variant.startswith("chain="):
        spec = variant.partition("=")[2]
        return list(REFINE) if spec == "sgm" else [x for x in spec.split("+") if x]
    raise SystemExit(f"unknown variant {variant!r}: +step, -step, chain=a+b or selection=<fit>")


def colour_options(cost: str, values, chain=(), vote: bool = False) -> dict:
    """The options that turn colour on for ``cost`` with the chosen ``values`` (with ``vote``,
    the voting step's regions too, where the chain votes)."""
    opts = {"adcensus.colour": True} if cost == "adcensus" else {}
    if values.get("aggregation") == "cbca":
        opts["cbca.colour"] = True
    if vote and "vote" in chain:
        opts["vote.colour"] = True
    return opts


def _merged(old, new):
    """``old`` records with the (label, variant) rows run again replaced where they were, and the
    new variants after their label's last row (a label's first variant stays its baseline)."""
    fresh: dict = {}
    for r in new:
        fresh.setdefault((r["label"], r["variant"]), []).append(r)
    out, placed = [], set()
    for i, r in enumerate(old):
        key = (r["label"], r["variant"])
        if key in fresh:
            if key not in placed:
                out += fresh[key]
                placed.add(key)
        else:
            out.append(r)
        last_of_label = i + 1 == len(old) or old[i + 1]["label"] != r["label"]
        if last_of_label:  # this label's variants not in the old file go here
            for k, rows in fresh.items():
                if k[0] == r["label"] and k not in placed and all(x["variant"] != k[1] for x in old):
                    out += rows
                    placed.add(k)
    out += [x for k, rows in fresh.items() if k not in placed for x in rows]
    return out


def _record(label, variant, chain, s, disp):
    ev = metrics.evaluate(disp, s.gt, s.nonocc)
    return dict(label=label, variant=variant, chain=list(chain), scene=s.name, **{k: ev[k] for k in METRICS})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--protocol", default=str(ROOT / "config" / "protocol.yaml"))
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results" / "protocol.json"))
    ap.add_argument("--splits", nargs="+", default=None)
    ap.add_argument("--labels", default=",".join(LABELS))
    ap.add_argument("--variants", default="", help="comma list for every label (default: VARIANTS per label)")
    ap.add_argument("--paper-chain", action="store_true", help="also: the paper's best per cost with SGM's chain")
    ap.add_argument("--pandora-check", action="store_true", help="also: SGM as Pandora's census5 + SGM")
    ap.add_argument("--colour", action="store_true", help="also: COLOUR_LABELS gray against colour")
    ap.add_argument("--colour-labels", default=",".join(COLOUR_LABELS), help="with --colour: these instead")
    ap.add_argument("--merge", action="store_true", help="keep the --out file's other rows, replace the ones run")
    ap.add_argument("--side", choices=("test", "tune"), default="test", help="the splits' side to run on")
    ap.add_argument("--out", default=None, help=f"default: {OUT.name} ({OUT_TUNE.name} with --side tune)")
    args = ap.parse_args(argv)
    args.out = args.out or str(OUT_TUNE if args.side == "tune" else OUT)
    doc = protocol.load(args.protocol)
    result = json.loads(Path(args.results).read_text())
    chosen = {s["name"]: s["chosen"] for s in result["splits"]}
    out = dict(metrics=list(METRICS), splits=[])
    for name in args.splits or protocol.splits(doc):
        split = next(s for s in result["splits"] if s["name"] == name)
        side = protocol.split(doc, name)
        scenes = protocol.load_scenes(getattr(side, args.side), WORK / "scenes", colour=args.colour)
        records = []
        jobs = []
        for label in filter(None, args.labels.split(",")):
            wanted = args.variants.split(",") if args.variants else VARIANTS.get(label, ("+planefit",))
            jobs.append((label, ["as chosen", *wanted]))
        if args.paper_chain:
            for label in dict.fromkeys(split["best_paper_per_cost"].values()):
                jobs.append((label, ["as chosen", "chain=sgm"]))
        if args.colour:
            jobs += [(label, ["as chosen", *COLOUR_VARIANTS.get(label, ("colour", "colour+vote"))])
                     for label in filter(None, args.colour_labels.split(","))]  # fmt: skip
        for label, wanted in jobs:
            method, cost = label.rsplit("-", 1)
            method = method.partition("+")[0]  # sgm+cbca: the variant's options are in the chosen values
            values = dict(chosen[name][label])
            with warnings.catch_warnings():  # protocol.json keeps the legacy option spellings
                warnings.simplefilter("ignore", FutureWarning)
                base = values.get("refine") or check_options(method, values, cost=cost)["refine"]
                for variant in wanted:
                    setting = "=" in variant and not variant.startswith("chain=")  # an option, the same chain
                    same = variant in ("as chosen", "colour", "colour+vote", "colour+lab") or setting
                    chain = list(base) if same else variant_chain(base, variant)
                    for s in scenes:
                        opts = dict(values, refine=chain)
                        if setting:
                            key, _, text = variant.partition("=")
                            opts[key] = yaml.safe_load(text)
                        if variant.startswith("colour"):
                            opts.update(colour_options(cost, values, chain, variant == "colour+vote"), colour=s.colour)
                            if variant == "colour+lab":
                                opts["lab"] = True
                        d = match(s.left, s.right, method=method, cost=cost, ndisp=s.ndisp, **opts)
                        records.append(_record(label, variant, chain, s, d))
                    mean = sum(r["bad2_nonocc"] for r in records if r["label"] == label and r["variant"] == variant)
                    print(f"{name} {label} {variant}: mean bad-2 {mean / len(scenes):.2f}", flush=True)
        if args.pandora_check:
            peer = {r["scene"]: r for r in split["records"] if r["label"] == "pandora-census5-sgm"}
            label = "census5 + SGM at Pandora's settings"
            for s in scenes:  # the first variant of a label is its baseline
                r = peer[s.name]
                records.append(dict(label=label, variant="Pandora 1.9 (its own run)", chain=[], scene=s.name,
                                    **{k: r[k.replace("_nonocc", "")] for k in METRICS}))  # fmt: skip
            for s in scenes:
                d = match(s.left, s.right, method="sgm", cost="census", ndisp=s.ndisp, **AS_PANDORA)
                records.append(_record(label, "stereomatch sgm", (), s, d))
            mean = sum(r["bad2_nonocc"] for r in records if r["label"] == label and r["variant"] == "stereomatch sgm")
            print(f"{name} {label}: mean bad-2 {mean / len(scenes):.2f}", flush=True)
        out["splits"].append(dict(name=name, records=records))
    if args.merge and Path(args.out).exists():  # the rows not run now stay as they were
        old = {s["name"]: s for s in json.loads(Path(args.out).read_text())["splits"]}
        for split in out["splits"]:
            split["records"] = _merged(old.get(split["name"], {}).get("records", []), split["records"])
        out["splits"] += [s for n, s in old.items() if n not in {x["name"] for x in out["splits"]}]
        order = list(protocol.splits(doc))
        out["splits"].sort(key=lambda x: order.index(x["name"]) if x["name"] in order else len(order))
    Path(args.out).write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
