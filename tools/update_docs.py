"""Regenerate everything generated in the docs from its source (``make docs``).

Each generated block sits between ``<!-- NAME:begin -->`` and ``<!-- NAME:end -->`` in its file:

* ``methods`` in docs/options.md — ``stereomatch methods --markdown`` (the registry; the only
  option table);
* ``results`` in README.md — the test-split summary from benchmarks/results/protocol.json and the
  paper scorecard's count from benchmarks/results/paper-real/reproduction.md;
* ``scorecard`` in docs/reproduction.md — that scorecard, whole.

and two files are written whole: benchmarks/results/protocol.md (every split's results, from
protocol.json; the confidence measures' sparsification AUCs from confidence.json; the ablations
from ablation.json) and
benchmarks/results/protocol-forest.png with the rows it plots in protocol-forest.json.
``python tools/update_docs.py --check`` (tests/test_docs.py) exits 1 naming every file whose
generated part differs from its source.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np

from stereomatch.registry import protocol_combinations

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
PROTOCOL = RESULTS / "protocol.json"
SCORECARD = RESULTS / "paper-real" / "reproduction.md"
CONFIDENCE = RESULTS / "confidence.json"
ABLATION = RESULTS / "ablation.json"
LOFO = RESULTS / "lofo.json"

#: The peers every comparison is made against, most demanding first: each at its documented
#: settings and, where the protocol tuned it, tuned on the tune side with our search.
PEERS = ("pandora-full", "pandora-full-tuned", "pandora-census5-sgm", "opencv_sgbm", "opencv_sgbm-tuned")
PEER_NAMES = {
    "pandora-full": "Pandora 1.9 full pipeline (census5 + SGM + vfit + median + cross check + median), documented",
    "pandora-full-tuned": "Pandora 1.9 full pipeline, tuned on the tune side (our search and budget)",
    "pandora-census5-sgm": "Pandora 1.9 census5 + SGM, documented",
    "opencv_sgbm": "cv2.StereoSGBM (LR check, uniqueness, speckle filter), OpenCV's sample settings",
    "opencv_sgbm-tuned": "cv2.StereoSGBM, tuned on the tune side (our search and budget)",
}
#: The reference of the headline comparison: the better on the test scenes of these two.
REFERENCES = ("pandora-full", "pandora-full-tuned")


def reference(split: dict) -> str:
    """The better (lower mean test bad-2) of Pandora's documented and tuned full pipeline."""
    from stereomatch import evidence

    summ = {r["label"]: r["bad2"] for r in evidence.summary(split["records"]) if r["label"] in REFERENCES}
    return min(summ, key=summ.get) if summ else REFERENCES[0]


def _peers(split: dict) -> list[str]:
    labels = {r["label"] for r in split["records"]}
    return [p for p in PEERS if p in labels]


#: The combinations beyond the paper, in their published order: the methods' protocol tags.
BEYOND = tuple(protocol_combinations())


def _ours(split: dict) -> list[str]:
    """The combinations compared with the peers: the paper's best per cost (chosen on the tune
    side), then those beyond the paper."""
    labels = {r["label"] for r in split["records"]}
    best = list(dict.fromkeys(split.get("best_paper_per_cost", {}).values()))
    return best + [b for b in BEYOND if b in labels and b not in best]


NOTES = (
    "bad-δ: % of non-occluded pixels whose error exceeds δ px at the working resolution (MiddEval3 Q: "
    "quarter size, so bad-2 is 8 px at full size and bad-0.5 MiddEval3's bad-2.0; 2005/2006: third size, "
    "bad-2 is 6 px at full size); the full-resolution columns scale the errors by the set's factor.",
    "Holes: every score fills a map's holes from the background along the row first, and a row with none "
    "from the nearest filled rows (stereomatch.metrics), "
    "so no method gains by leaving pixels out; density is the share a method estimated itself before any "
    "filling (ours fill what their left-right check rejects: the filled column; a peer's density is its "
    "output's, and Pandora's full pipeline interpolates what its cross check rejects itself).",
    "Ours: each combination with the values chosen on the split's tune side (protocol.json, `chosen`); the "
    "peers at their documented settings and tuned on the same tune side by the same coordinate search "
    "(protocol.json, `peer_chosen`). Seconds: in-process after a warm-up, 2 cores.",
    "Disparity range: MiddEval3's published ndisp; 2005/2006: the ground truth's encoding (8-bit ÷ 3: 88 "
    "at third size), the same for every scene, so no range reads a test scene's ground truth.",
    "Provenance of what is not tuned per split. From generated scenes only: the P1/P2 grid centres of SGM and "
    "MGM (semiglobal.GRID_CENTRES, benchmarks/derive_grid_centres.py), planefit's knobs, the confidence "
    "measures. From the literature and the peers' defaults: AD-Census's window and lambdas and the voting and "
    "cross-arm knobs (Mei et al. 2011), the census window's default (5x5, Pandora's), the colour rows' "
    "definitions. **Seen in design** (chosen with the 21 "
    "real scenes in view): the semi-global refinement chain (lr_check, speckle, vote, fill, median) and the "
    "knobs outside each tune space (HOG's norm, block and bins; BP's iterations and levels; PatchMatch's "
    "window sampling and rounds, checked on Tsukuba/Cones).",
)


def category_markdown(split: dict) -> list[str]:
    """Mean test bad-2 per scene category (stereomatch.difficulty: a rule on the scene itself)."""
    from stereomatch.difficulty import CATEGORIES

    cats = split.get("categories")
    if not cats:
        return []
    members = {c: [sc for sc, cs in cats.items() if c in cs] for c in CATEGORIES}
    per: dict[str, dict[str, float]] = {}
    for r in split["records"]:
        per.setdefault(r["label"], {})[r["scene"]] = r["bad2"]
    lines = ["", "Per scene category (`stereomatch.difficulty`: fixed thresholds on the scene's own views and ground "
             "truth, set before any score per category was seen; a scene may fall into several or none): mean "
             "bad-2 nonocc (%) over the test scenes of each category.", "",
             "| method-cost | " + " | ".join(f"{c} ({len(m)})" for c, m in members.items()) + " | none of these ("
             f"{sum(1 for cs in cats.values() if not cs)}) |", "|---|" + "---|" * (len(members) + 1)]  # fmt: skip
    plain = [sc for sc, cs in cats.items() if not cs]
    for label in _ours(split) + _peers(split):
        if label not in per:
            continue
        cells = [f"{np.mean([per[label][sc] for sc in m]):.2f}" if m else "—" for m in [*members.values(), plain]]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines + [""]


def protocol_markdown(result: dict) -> str:
    from stereomatch import evidence

    m = result["machine"]
    lines = ["# The evaluation protocol's results (generated by `make docs` from protocol.json)", "",
             f"Measured by `make bench-protocol` (benchmarks/bench_protocol.py) on {m['cpu_count']} cores, Python "
             f"{m['python']}, OpenCV {m['opencv']}. Splits: config/protocol.yaml.", ""]  # fmt: skip
    for split in result["splits"]:
        later = sorted({r["label"] for r in split["records"] if r.get("later_run")})
        notes = NOTES
        retimed = sorted({r["label"] for r in split["records"] if r.get("retimed")})
        if retimed:
            notes += (
                f"{', '.join(retimed)}: their seconds measured again alone (`bench_protocol.py --retime`): the "
                "first measurement overlapped other work on the machine; accuracy is the main run's.",
            )
        if later:
            notes += (f"{', '.join(later)}: tuned and tested in a later run on the same machine "
                      "(`bench_protocol.py --merge`); the others and the peers in one run.",)  # fmt: skip
        lines.append(evidence.results_markdown(split, split["records"], _ours(split), _peers(split), notes))
        lines += category_markdown(split)
        chosen = {**split["chosen"], **split.get("peer_chosen", {})}
        lines.append("Chosen on the tune side: " + "; ".join(f"{k} {v}" for k, v in chosen.items()) + ".")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


MEASURE_NAMES = {"lr": "left-right", "pkrn": "peak ratio", "combined": "product (the default)"}


def confidence_markdown(conf: dict) -> str:
    """The sparsification section of protocol.md, from benchmarks/results/confidence.json."""
    from stereomatch import evidence, protocol

    dens = conf["densities"]
    at = {f"{int(round(100 * q))} %": dens.index(q) for q in (0.5, 0.75, 0.9, 1.0)}
    lines = ["## Confidence: sparsification on the test sides", "",
             "Measured by `benchmarks/bench_confidence.py`: each combination at its tune-side values, every pixel "
             "with ground truth ranked by a confidence measure (none has a parameter), the most confident kept "
             "first. AUC: the area under the non-occluded bad-2 (%) of the kept pixels over the kept share from "
             "5 % to 100 % (lower is better; the oracle ranks by the true error, so no measure can go below it). "
             "Columns at a share: the bad-2 of the most confident pixels kept at that share, mean over the test "
             "scenes. Δ vs left-right: the mean paired difference of AUC with its 95 % bootstrap interval, "
             "resampling scene families. The measures have no parameter fitted to data (the 5 px ambiguity window "
             "was set a priori); the combinations themselves carry the README's **seen in design** caveat "
             "(their grid centres and refinement chain were chosen with all 21 scenes in view).", ""]  # fmt: skip
    for split in conf["splits"]:
        recs = split["records"]
        lines += [f"### {split['name']} ({len(split['test'])} test scenes)", "",
                  "| method-cost | confidence | bad-2 AUC | oracle AUC | " + " | ".join(f"bad-2 kept {k}" for k in at)
                  + " | avgerr AUC (px) | Δ AUC vs left-right [95 %] |",
                  "|---|---|---|---|" + "---|" * len(at) + "---|---|"]  # fmt: skip
        for label in dict.fromkeys(r["label"] for r in recs):
            rows = [r for r in recs if r["label"] == label]
            families = [protocol.family(r["scene"].split("/", 1)[-1]) for r in rows]
            for m in conf["measures"]:
                auc = [r[m]["bad2"]["auc"] for r in rows]
                cells = [f"{np.mean([r[m]['bad2']['curve'][i] for r in rows]):.2f}" for i in at.values()]
                if m == "lr":
                    delta = "—"
                else:
                    d = [a - r["lr"]["bad2"]["auc"] for a, r in zip(auc, rows)]
                    lo, hi = evidence.cluster_interval(d, families)
                    delta = f"{np.mean(d):+.2f} [{lo:+.2f}, {hi:+.2f}]"
                oracle = np.mean([r[m]["bad2"]["oracle_auc"] for r in rows])
                avg = np.mean([r[m]["avgerr"]["auc"] for r in rows])
                lines.append(f"| {label} | {MEASURE_NAMES[m]} | {np.mean(auc):.2f} | {oracle:.2f} | "
                             + " | ".join(cells) + f" | {avg:.3f} | {delta} |")  # fmt: skip
        lines.append("")
    return "\n".join(lines)


def ablation_markdown(abl: dict) -> str:
    """The ablation section of protocol.md, from benchmarks/results/ablation.json."""
    from stereomatch import evidence, protocol

    cols = abl["metrics"]
    lines = ["## Ablations: one step added, alone, on the test sides", "",
             "Measured by `benchmarks/bench_ablation.py`: each combination at its tune-side values, its chain as "
             "chosen, with a step inserted after `lr_check` (+; the step's own options at their defaults), with "
             "each refinement step off in turn (−), and the paper's best per cost with the semi-global chain "
             "(chain=sgm), and colour against gray (colour: the same values with AD-Census's AD over RGB, "
             "`adcensus.colour`, and the cross arms bounded on RGB, `cbca.colour`; colour+vote: the voting "
             "step's regions on RGB too, `vote.colour`). "
             "The last rows are a cross-implementation check: this project's SGM configured as "
             "Pandora 1.9's census 5x5 + SGM (P1 8, P2 32, constant P2, 8 paths, integer winner, no refinement) "
             "beside Pandora's own run on the same scenes; a Δ far from 0 there means the two implementations differ "
             "beyond their documented settings (the metric fills both maps' holes alike), and Pandora's rows above "
             "carry that difference. "
             "Means over the test scenes (non-occluded pixels, %; avgerr in px). Δ: the mean paired difference of "
             "bad-2 against the first row of each block, its 95 % bootstrap interval resampling scene families, and "
             "the "
             "exact sign-flip p over families (no multiplicity correction: each row is one planned comparison). "
             "planefit's knobs were set a priori on generated scenes; the chains as chosen carry the README's "
             "**seen in design** caveat.",
             ""]  # fmt: skip
    for split in abl["splits"]:
        recs = split["records"]
        lines += [f"### {split['name']}", "",
                  "| method-cost | chain | " + " | ".join(c.replace("_nonocc", "") for c in cols)
                  + " | Δ bad-2 [95 %] | p |", "|---|---|" + "---|" * len(cols) + "---|---|"]  # fmt: skip
        for label in dict.fromkeys(r["label"] for r in recs):
            order = list(dict.fromkeys(r["variant"] for r in recs if r["label"] == label))
            base = {r["scene"]: r for r in recs if r["label"] == label and r["variant"] == order[0]}
            for variant in order:  # the first: the baseline ("as chosen", or the peer's own run)
                rows = [r for r in recs if r["label"] == label and r["variant"] == variant]
                means = " | ".join(f"{np.mean([r[c] for r in rows]):.2f}" for c in cols)
                if variant == order[0]:
                    delta, p = "—", "—"
                else:
                    d = [r["bad2_nonocc"] - base[r["scene"]]["bad2_nonocc"] for r in rows]
                    fam = [protocol.family(r["scene"].split("/", 1)[-1]) for r in rows]
                    lo, hi = evidence.cluster_interval(d, fam)
                    delta, p = f"{np.mean(d):+.2f} [{lo:+.2f}, {hi:+.2f}]", f"{evidence.sign_flip(d, fam):.3f}"
                chain = ", ".join(rows[0]["chain"]) or "no refinement"
                lines.append(f"| {label} | {variant}: {chain} | {means} | {delta} | {p} |")
        lines.append("")
    return "\n".join(lines)


def forest_rows(result: dict) -> list[dict]:
    from stereomatch import evidence

    rows = []
    for split in result["splits"]:
        ours = _ours(split)[:4]
        for c in evidence.comparisons(split["records"], ours, (reference(split),)):
            rows.append(dict(split=split["name"], **{k: c[k] for k in ("ours", "peer", "mean", "lo", "hi", "verdict")}))
    return rows


def recommendation(result: dict) -> tuple[str, str | None, dict[str, float]] | None:
    """The combination to recommend, chosen on the tune sides only: the lowest mean tune-side
    objective (in-sample bad-2 of its tune-side choice) over the splits, among those tuned on
    every split; and the runner-up. None without any."""
    objectives: dict[str, list[float]] = {}
    for split in result["splits"]:
        for label, v in split.get("tune_objective", {}).items():
            if label in split.get("peer_chosen", {}):  # a peer, not a candidate
                continue
            if v is not None and v == v:  # NaN: not tuned on this split (reused another's choice)
                objectives.setdefault(label, []).append(float(v))
    mean = {k: sum(v) / len(v) for k, v in objectives.items() if len(v) == len(result["splits"])}
    if not mean:
        return None
    ranked = sorted(mean, key=mean.get)
    return ranked[0], (ranked[1] if len(ranked) > 1 else None), mean


def tiers(result: dict, mean: dict[str, float]) -> tuple[str | None, str | None, dict[str, float], float]:
    """The two tiers of issue "Strongest where stereo is hard", each the lowest mean tune-side
    objective (``mean``, :func:`recommendation`) among the candidates fast enough: the fast tier
    within a third of the reference's mean time per pair, the most accurate within the
    reference's (times: means over every split's test scenes, a measure no accuracy choice
    reads). Returns (fast, accurate, seconds per label, the reference's seconds)."""
    secs: dict[str, list[float]] = {}
    ref_secs: list[float] = []
    for split in result["splits"]:
        ref = reference(split)
        for r in split["records"]:
            if "seconds" not in r:
                continue
            if r["label"] == ref:
                ref_secs.append(r["seconds"])
            elif r["label"] in mean:
                secs.setdefault(r["label"], []).append(r["seconds"])
    t = {k: float(np.mean(v)) for k, v in secs.items()}
    t_ref = float(np.mean(ref_secs)) if ref_secs else float("nan")

    def best(limit):
        ok = [k for k in mean if k in t and t[k] <= limit]
        return min(ok, key=mean.get) if ok else None

    return best(t_ref / 3), best(t_ref), t, t_ref


def pooled_rows(result: dict, labels: list[str]) -> list[dict]:
    """Each label's per-scene records pooled over every split's test side, beside the reference
    (each split's own: :func:`reference`), with the paired comparison over the pooled families."""
    from stereomatch import evidence, protocol

    ref_recs, recs = [], {lab: [] for lab in labels}
    for split in result["splits"]:
        ref = reference(split)
        for r in split["records"]:
            if r["label"] == ref:
                ref_recs.append(dict(r, label="reference"))
            if r["label"] in recs:
                recs[r["label"]].append(r)
    rows = []
    for lab, rs in recs.items():
        if len(rs) != len(ref_recs) or not rs:
            continue
        row = dict(label=lab, scenes=len(rs))
        for m in ("bad2", "bad1", "avgerr", "rms", "seconds"):
            row[m] = float(np.mean([r[m] for r in rs])) if all(m in r for r in rs) else float("nan")
            row[f"ref_{m}"] = float(np.mean([r[m] for r in ref_recs])) if all(m in r for r in ref_recs) else np.nan
        fam = [protocol.family(str(r["scene"]).rpartition("/")[2]) for r in rs]
        by_scene = {r["scene"]: r for r in ref_recs}
        for m in ("bad2", "bad1"):
            if all(m in r for r in rs) and all(r["scene"] in by_scene and m in by_scene[r["scene"]] for r in rs):
                ours_m, ref_m = [r[m] for r in rs], [by_scene[r["scene"]][m] for r in rs]
                row[f"ratio_{m}"] = evidence.ratio_interval(ours_m, ref_m, fam)
                row[f"scene_ratios_{m}"] = [o / f for o, f in zip(ours_m, ref_m) if f > 0]
            if all(m in r for r in rs + ref_recs):
                c = evidence.comparisons(
                    rs + ref_recs,
                    [lab],
                    ["reference"],
                    metric=m,
                    family=lambda sc: protocol.family(str(sc).rpartition("/")[2]),
                )[0]
                row[f"cmp_{m}"] = c
        rows.append(row)
    return rows


def lofo_lines(lofo: dict | None, result: dict | None) -> list[str]:
    """The shipped defaults' procedure out of sample (bench_protocol.py --lofo), beside Pandora's
    documented full pipeline on the same scenes (the protocol's test-side runs cover all 21)."""
    from stereomatch import evidence, protocol

    if not lofo or not result:
        return []
    peer = {}
    for split in result["splits"]:
        for r in split["records"]:
            if r["label"] == "pandora-full":
                peer[r["scene"]] = r
    lines = []
    for label, v in lofo.items():
        recs = v["records"]
        if not all(r["scene"] in peer for r in recs):
            continue
        fam = lambda sc: protocol.family(str(sc).rpartition("/")[2])  # noqa: E731
        both = recs + [dict(peer[r["scene"]], label="pandora-full") for r in recs]
        cells = []
        for m in ("bad2", "bad1"):
            c = evidence.comparisons(both, [label], ["pandora-full"], metric=m, family=fam)[0]
            ours, theirs = np.mean([r[m] for r in recs]), np.mean([peer[r["scene"]][m] for r in recs])
            ci = f"[{c['lo']:+.2f}, {c['hi']:+.2f}]"
            cells.append(f"{m.replace('bad', 'bad-')} {ours:.2f} % vs {theirs:.2f} % (ratio {ours / theirs:.2f}; Δ "
                         f"{c['mean']:+.2f} {ci}, p {c['p']:.4f}, {c['verdict']})")  # fmt: skip
        n_fam = len({fam(r["scene"]) for r in recs})
        lines.append(
            f"**The shipped defaults, out of sample:** {label}'s defaults were chosen on all {len(recs)} "
            f"scenes, so no test side is left for them; their procedure, leaving one of the {n_fam} scene "
            f"families out at a time (`bench_protocol.py --lofo`), gives {'; '.join(cells)}, against "
            "Pandora's documented full pipeline on the same scenes. **Seen in design** as the test sides are: "
            "the refinement chain and the knobs outside the tune space were chosen with all 21 scenes in view. "
            "Source: benchmarks/results/lofo.json."
        )
        lines.append("")
    return lines


def readme_results(result: dict | None, scorecard: str | None, lofo: dict | None = None) -> str:
    from stereomatch import evidence

    lines = []
    if result is None:
        lines.append("No protocol results yet: run `make bench-protocol`, then `make docs`.")
    else:
        lines += ["Mean bad-2 and bad-1 nonocc (%) on each split's **test** scenes, which no parameter choice saw; "
                  "Δ: ours minus the reference (the better on these test scenes of Pandora's full pipeline at its "
                  "documented settings and tuned on the tune side with our search and budget), with its 95 % "
                  "cluster-bootstrap interval over the test scene families and the Holm-corrected sign-flip p. The "
                  f"{evidence.VERDICT_RULE}. Every combination the protocol ran is listed, and every peer at its "
                  "documented and its tuned settings. **Seen in design:** the refinement chain and the knobs outside "
                  "the tune space were chosen with all 21 scenes in view, so these test numbers flatter the lead "
                  "over Pandora (an outside check of the shipped defaults on 20 scenes this project never had found "
                  "sgm-census at 0.90x Pandora's full pipeline on bad-2). Source: "
                  "[benchmarks/results/protocol.md](benchmarks/results/protocol.md), which adds bad-0.5/4, avgerr, "
                  "rms, A90, the full-resolution equivalents, density before filling and time per megapixel.",
                  ""]  # fmt: skip
        rec = recommendation(result)
        if rec:
            top, runner, mean = rec
            tested = []
            for split in result["splits"]:
                summ = {r["label"]: r for r in evidence.summary(split["records"])}
                vs = evidence.comparisons(split["records"], [top], [runner]) if runner else []
                text = f"{split['name']} {summ[top]['bad2']:.2f} %" if top in summ else split["name"] + " —"
                if vs:
                    c = vs[0]
                    text += (f" (vs {runner}: {c['mean']:+.2f} [{c['lo']:+.2f}, {c['hi']:+.2f}], p {c['p']:.3f}, "
                             f"{c['verdict']})")  # fmt: skip
                tested.append(text)
            second = mean.get(runner, float("nan"))
            reused = sorted({k for sp in result["splits"] for k, v in sp.get("tune_objective", {}).items()
                             if (v is None or v != v) and k not in sp.get("peer_chosen", {})})  # fmt: skip
            why = (f" Combinations not tuned on every split ({', '.join(reused)}: they reuse another's tune-side "
                   "values) are not candidates." if reused else "")  # fmt: skip
            lines += [f"**What to use:** {top}, chosen on the tune sides only (the lowest mean tune-side bad-2 over "
                      f"the splits, {mean[top]:.2f} % in-sample; runner-up {runner}, {second:.2f} %). On the test "
                      f"sides: {'; '.join(tested)}.{why}", ""]  # fmt: skip
            fast, accurate, t, t_ref = tiers(result, mean)
            if fast or accurate:

                def tier(k):
                    return (f"{k} ({mean[k]:.2f} % tune-side, {t[k]:.3f} s per pair, {t[k] / t_ref:.2f}x the "
                            "reference's)" if k else "none")  # fmt: skip

                same = accurate == fast
                lines += ["**Tiers**, each the lowest mean tune-side bad-2 among the combinations fast enough (mean "
                          f"time per pair over the test scenes; the reference's {t_ref:.3f} s): fast, within a third "
                          f"of the reference's time: {tier(fast)}; most accurate, within the reference's time: "
                          + ("the same: no slower combination has a lower tune-side objective." if same
                             else f"{tier(accurate)}."), ""]  # fmt: skip
            pooled = pooled_rows(result, [x for x in (top, runner) if x])
            if pooled:
                n = pooled[0]["scenes"]
                lines += [f"Pooled over both test sides ({n} scenes, each run with values tuned on the other "
                          "dataset), against each split's reference; ratio: ours / reference of the pooled means, "
                          "with its 95 % interval resampling scene families (the goal: ≤ 0.75 on bad-2 and bad-1, "
                          "with the corrected test rejecting). Families are resampled and "
                          "sign-flipped across both sets; the p is this pair's alone.", "",
                          "| method-cost | bad-2 (%) | ratio | Δ [95 %], p, verdict | bad-1 (%) | ratio | "
                          "Δ [95 %], p, verdict | avgerr (px) | rms (px) | s / pair |",
                          "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
                for r in pooled:
                    cells = []
                    for m in ("bad2", "bad1"):
                        c = r.get(f"cmp_{m}")
                        q = r.get(f"ratio_{m}")
                        cells += [f"{r[m]:.2f}", f"{q[0]:.2f} [{q[1]:.2f}, {q[2]:.2f}]" if q
                                  else f"{r[m] / r[f'ref_{m}']:.2f}",
                                  f"{c['mean']:+.2f} [{c['lo']:+.2f}, {c['hi']:+.2f}], p {c['p']:.4f}, {c['verdict']}"
                                  if c else "—"]  # fmt: skip
                    lines.append(f"| {r['label']} | " + " | ".join(cells) + f" | {r['avgerr']:.2f} | {r['rms']:.2f} | "
                                 f"{r['seconds']:.3f} |")  # fmt: skip
                ref = pooled[0]
                lines += [f"| reference (Pandora, the better of documented / tuned per split) | {ref['ref_bad2']:.2f} "
                          f"| 1 | — | {ref['ref_bad1']:.2f} | 1 | — | {ref['ref_avgerr']:.2f} | {ref['ref_rms']:.2f} | "
                          f"{ref['ref_seconds']:.3f} |", ""]  # fmt: skip
                top_row = pooled[0]
                spread = top_row.get("scene_ratios_bad2")
                if spread:
                    q10, q50, q90 = np.quantile(spread, [0.1, 0.5, 0.9])
                    wins = sum(v < 1 for v in spread)
                    lines += [f"On one scene the ratio spreads far wider: {top_row['label']}'s bad-2 over the "
                              "reference's, scene by scene, has median "
                              f"{q50:.2f}, 10th-90th percentile {q10:.2f}-{q90:.2f}, range {min(spread):.2f}-"
                              f"{max(spread):.2f}; lower than the reference's on {wins} of {len(spread)} test scenes. "
                              f"Neither covers scenes unlike these {len(spread)} (the outside check above).",
                              ""]  # fmt: skip
        for split in result["splits"]:
            summ = {r["label"]: r for r in evidence.summary(split["records"])}
            best_of = {v: k for k, v in split.get("best_paper_per_cost", {}).items()}
            ref = reference(split)
            comp = {m: {c["ours"]: c for c in evidence.comparisons(split["records"], _ours(split), (ref,), metric=m)}
                    for m in ("bad2", "bad1")}  # fmt: skip
            lines += [f"**{split['name']}** — tuned on {len(split['tune'])} scenes, tested on {len(split['test'])}; "
                      f"reference: {ref}:", "",
                      "| method-cost | bad-2 (%) | Δ bad-2 vs reference [95 %], p (Holm) | bad-1 (%) | Δ bad-1 vs "
                      "reference [95 %], p (Holm) | s / pair |", "|---|---|---|---|---|---|"]  # fmt: skip
            for label in _ours(split) + _peers(split):
                if label not in summ:
                    continue
                s = summ[label]
                cells = []
                for m in ("bad2", "bad1"):
                    c = comp[m].get(label)
                    cells.append(f"{c['mean']:+.2f} [{c['lo']:+.2f}, {c['hi']:+.2f}], p {c['p_adj']:.3f} "
                                 f"{c['verdict']}" if c else "—")  # fmt: skip
                name = PEER_NAMES.get(label, label)
                if label in best_of:
                    name += f" (the paper's best with {best_of[label].upper()})"
                lines.append(f"| {name} | {s['bad2']:.2f} | {cells[0]} | {s['bad1']:.2f} | {cells[1]} | "
                             f"{s['seconds']:.3f} |")  # fmt: skip
            lines.append("")
        lines += lofo_lines(lofo, result)
        lines.append("![Paired differences with Pandora's full pipeline on the test splits]"
                     "(benchmarks/results/protocol-forest.png)")  # fmt: skip
    lines.append("")
    if scorecard:
        m = re.search(r"\*\*(\d+) of (\d+) values within ±([0-9.]+)\*\*", scorecard)
        scenes = re.search(r"This run: (\d+) image pairs \(([^)]*)\)", scorecard)
        if m:
            n = scenes.group(1) if scenes else "?"
            lines.append(
                f"**Paper scorecard: {m.group(1)} of {m.group(2)} Table 3 values within ±{m.group(3)}** of the "
                f"published ones, on {n} real Middlebury pairs (`benchmarks/paper-real.yaml`: five MiddEval3 Q and "
                "sixteen 2005/2006 scenes; in-sample: the shipped defaults were chosen on these scenes); the whole "
                "scorecard and what differs from the paper: [docs/reproduction.md](docs/reproduction.md)."
            )
    return "\n".join(lines).rstrip() + "\n"


def _blocks() -> dict[Path, dict[str, str]]:
    from stereomatch.listing import describe

    result = json.loads(PROTOCOL.read_text()) if PROTOCOL.exists() else None
    scorecard = SCORECARD.read_text() if SCORECARD.exists() else None
    return {
        ROOT / "docs" / "options.md": {"methods": describe(markdown=True)},
        ROOT / "README.md": {
            "results": readme_results(result, scorecard, json.loads(LOFO.read_text()) if LOFO.exists() else None)
        },
        ROOT / "docs" / "reproduction.md": {
            "scorecard": (scorecard or "No scorecard yet: see benchmarks/results/paper-real/README.md.\n").replace(
                "# Reproduction scorecard", "### The scorecard"
            )
        },
    }


def _replace(text: str, name: str, body: str, path: Path) -> str:
    begin, end = f"<!-- {name}:begin -->\n", f"<!-- {name}:end -->"
    if begin not in text or end not in text:
        raise SystemExit(f"{path}: no <!-- {name}:begin/end --> markers")
    head, rest = text.split(begin, 1)
    return head + begin + body + end + rest.split(end, 1)[1]


def rendered() -> dict[Path, str | bytes]:
    """Every generated file's expected text (whole files, or files with their blocks replaced)."""
    out: dict[Path, str | bytes] = {}
    for path, blocks in _blocks().items():
        text = path.read_text()
        for name, body in blocks.items():
            text = _replace(text, name, body, path)
        out[path] = text
    if PROTOCOL.exists():
        result = json.loads(PROTOCOL.read_text())
        text = protocol_markdown(result)
        if CONFIDENCE.exists():
            text += "\n" + confidence_markdown(json.loads(CONFIDENCE.read_text()))
        if ABLATION.exists():
            text += "\n" + ablation_markdown(json.loads(ABLATION.read_text()))
        out[RESULTS / "protocol.md"] = text
        out[RESULTS / "protocol-forest.json"] = json.dumps(forest_rows(result), indent=1) + "\n"
    return out


def main(argv: list[str]) -> int:
    check = "--check" in argv
    stale = []
    for path, text in rendered().items():
        if not path.exists() or path.read_text() != text:
            stale.append(path)
            if not check:
                path.write_text(text)
                print(f"updated {path.relative_to(ROOT)}")
    if not check and PROTOCOL.exists():
        from stereomatch import evidence

        rows = forest_rows(json.loads(PROTOCOL.read_text()))
        by_split: dict[str, list] = {}
        for r in rows:
            by_split.setdefault(r["split"], []).append(r)
        evidence.forest_plot(list(by_split.items()), RESULTS / "protocol-forest.png")
    if check and stale:
        print("stale (run make docs): " + ", ".join(str(p.relative_to(ROOT)) for p in stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
