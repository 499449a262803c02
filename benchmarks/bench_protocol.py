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

from stereomatch import difficulty, io, metrics, protocol, tuning
from stereomatch.registry import PAPER_COSTS, PAPER_METHODS, match_result, protocol_combinations
from stereomatch.timing import timed, timed_match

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
VARIANTS = {"cbca": {"aggregation": "cbca"}, "colour": {"adcensus.colour": True},
            "cbca+colour": {"aggregation": "cbca", "cbca.colour": True}}  # fmt: skip


def reads_colour(fixed) -> bool:
    """Whether a variant's fixed options turn a colour option on (its scenes then carry colour)."""
    return any(k.endswith(".colour") and v for k, v in fixed.items())


def method_of(label: str) -> tuple[str, dict]:
    """``"sgm+cbca"`` -> ("sgm", {"aggregation": "cbca"}); a plain method name -> (name, {})."""
    method, _, variant = label.partition("+")
    return method, dict(VARIANTS[variant]) if variant else {}


def parse(label: str) -> tuple[str, str, dict]:
    """``"sgm+cbca-census"`` -> ("sgm", "census", {"aggregation": "cbca"}): a record's label as its
    method, cost and the variant's fixed options."""
    m, cost = label.rsplit("-", 1)
    method, fixed = method_of(m)
    return method, cost, fixed


PEERS = {"opencv_sgbm": ("opencv_sgbm", "native", {"mode": "sgbm"})}
#: The peers tuned on the tune side with the same coordinate search as ours (their grids: the
#: spec's tune space for SGBM, :data:`PANDORA_SPACE` for Pandora), labelled ``<peer>-tuned``.
TUNED_PEERS = {"opencv_sgbm-tuned": ("opencv_sgbm", "native")}
PANDORA = {"pandora-census5-sgm": "census_sgm", "pandora-full": "full"}
#: Pandora's full pipeline's knobs (pandora_runner.full_pipeline), documented values first in
#: START: census window, libSGM's P1/P2 and P2 method with its alpha, beta, gamma (gamma_rel x P2),
#: the medians' size and the cross check's threshold; grids of the size ours get.
PANDORA_START = {"window": 5, "P1": 8, "P2": 32, "p2_method": "constant", "alpha": 1.0, "beta": 1,
                 "gamma_rel": 2.0, "filter_size": 3, "cross_check": 1.0}  # fmt: skip
PANDORA_SPACE = {"window": (3, 5), "P1": (2, 4, 8, 16), "P2": (16, 32, 64, 128),
                 "p2_method": ("constant", "negativeGradient", "inverseGradient"), "alpha": (0.5, 1.0, 2.0, 4.0),
                 "beta": (1, 4, 16), "gamma_rel": (1.5, 2.0, 4.0), "filter_size": (3, 5, 7),
                 "cross_check": (0.5, 1.0, 2.0)}  # fmt: skip


def ensure_pandora(venv: Path) -> Path:
    python = venv / "bin" / "python"
    if not python.exists():
        print(f"building {venv} (pip install pandora[sgm] rasterio) ...", flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "--quiet", "pandora[sgm]", "rasterio"], check=True)
    return python


def _pandora_jobs(tmp: Path, scenes) -> list[dict]:
    jobs = []
    for i, s in enumerate(scenes):
        for side, img in (("l", s.left), ("r", s.right)):
            io.write_png(tmp / f"{i}_{side}.png", np.clip(np.rint(img), 0, 255).astype(np.uint8))
        jobs.append(dict(name=str(i), left=str(tmp / f"{i}_l.png"), right=str(tmp / f"{i}_r.png"), ndisp=s.ndisp))
    return jobs


def run_pandora(python: Path, scenes, pipeline: str, knobs: dict | None = None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        jobs = _pandora_jobs(tmp, scenes)
        (tmp / "jobs.json").write_text(json.dumps(jobs))
        extra = [json.dumps(knobs)] if knobs is not None else []
        p = subprocess.run([str(python), str(RUNNER), str(tmp / "jobs.json"), str(tmp / "out"), pipeline, *extra],
                           capture_output=True, text=True)  # fmt: skip
        if p.returncode:
            raise RuntimeError(f"pandora failed: {p.stderr.strip().splitlines()[-1] if p.stderr else p.returncode}")
        secs = {r["name"]: r["seconds"] for r in map(json.loads, p.stdout.strip().splitlines())}
        return {scenes[int(k)].name: (np.load(tmp / "out" / f"{k}.npy"), v) for k, v in secs.items()}


def tune_pandora(python: Path, scenes, cache: Path, progress=None) -> tuple[dict, float]:
    """Pandora's full pipeline tuned on ``scenes`` by :func:`stereomatch.tuning.coordinate_search`
    (the search and rounds ours get) over :data:`PANDORA_SPACE` from its documented values; one
    runner process serves every evaluation, each (knobs, scene) cached in ``cache``."""
    digests = {s.name: tuning._digest(s) for s in scenes}
    mem = {}
    if cache.exists():
        for line in cache.read_text().splitlines():
            try:
                r = json.loads(line)
                if r.get("holes") == metrics.HOLE_RULE:  # scored under this hole rule (else: again)
                    mem[(r["values"], r["scene"])] = float(r["bad2"])
            except (ValueError, KeyError):
                continue
    t0, new = time.perf_counter(), [0]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        jobs = _pandora_jobs(tmp, scenes)
        server = subprocess.Popen([str(python), str(RUNNER), "--serve"], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True)  # fmt: skip

        def objective(values):
            key = json.dumps(sorted(values.items()))
            todo = [j for j, s in zip(jobs, scenes) if (key, digests[s.name]) not in mem]
            if todo:
                server.stdin.write(json.dumps(dict(jobs=todo, out=str(tmp / "out"), knobs=values)) + "\n")
                server.stdin.flush()
                while True:
                    line = server.stdout.readline()
                    if not line:
                        raise RuntimeError("pandora's runner stopped during a tuning")
                    if json.loads(line).get("done"):
                        break
                with open(cache, "a") as fh:
                    for j in todo:
                        s = scenes[int(j["name"])]
                        e = metrics.evaluate(np.load(tmp / "out" / f"{j['name']}.npy"), s.gt, s.nonocc)
                        mem[(key, digests[s.name])] = e["bad2_nonocc"]
                        fh.write(json.dumps(dict(values=key, scene=digests[s.name], bad2=e["bad2_nonocc"],
                                                 holes=metrics.HOLE_RULE)) + "\n")  # fmt: skip
                new[0] += len(todo)
                if progress is not None:
                    progress(new[0], 0, time.perf_counter() - t0)
            return float(np.mean([mem[(key, digests[s.name])] for s in scenes]))

        try:
            chosen = tuning.coordinate_search(PANDORA_SPACE, PANDORA_START, objective,
                                              admissible=lambda v: v["P2"] > v["P1"])  # fmt: skip
            best = objective(chosen)
        finally:
            server.stdin.close()
            server.wait()
    return chosen, best


def record(label, scene, disp, seconds, factor, validity=None, **extra):
    """Every metric of the field on the non-occluded pixels (bad-0.5/1/2/4, avgerr, rms, A90) at
    the working resolution and at full resolution (an error of e px is e x ``factor`` there:
    quarter size bad-0.5 is MiddEval3's bad-2.0), corr, the density of the method's own
    estimates before any filling (``validity`` 0; the finite pixels of a peer's map) with the
    share a step filled (4-6), and the time per pair, per megapixel and per gigadisparity."""
    e = metrics.evaluate(disp, scene.gt, scene.nonocc)
    own = np.isfinite(disp) if validity is None else validity == 0
    filled = 0.0 if validity is None else float(100.0 * np.isin(validity, (4, 5, 6)).mean())
    err = np.abs(metrics.densify(disp) - scene.gt)[np.isfinite(scene.gt) & np.asarray(scene.nonocc, bool)]
    full = {f"bad{t:g}_full": float(100.0 * np.mean(err * factor > t)) for t in (1.0, 2.0, 4.0)}
    nonocc = {k: e[f"{k}_nonocc"] for k in ("bad0.5", "bad1", "bad2", "bad4", "avgerr", "rms", "A90")}
    return dict(label=label, scene=scene.name, **{k.replace("_nonocc", ""): v for k, v in nonocc.items()},
                **full, avgerr_full=e["avgerr_nonocc"] * factor, rms_full=e["rms_nonocc"] * factor,
                bad2_all=e["bad2_all"], corr=e["corr"], density=float(100.0 * own.mean()), filled=filled,
                seconds=seconds, **_rates(seconds, disp.shape, scene.ndisp), ndisp=scene.ndisp,
                **extra)  # fmt: skip


def _rates(seconds: float, shape: tuple[int, int], ndisp: int) -> dict:
    """A record's time per megapixel and per gigadisparity (MiddEval3's time columns)."""
    return dict(seconds_per_mp=metrics.time_per_mp(seconds, shape),
                seconds_per_gd=metrics.time_per_gd(seconds, shape, ndisp))  # fmt: skip


def _current_spellings(*paths: Path) -> None:
    """Rewrite the option names of our combinations' stored values (protocol.json's ``chosen``,
    defaults-all.json's ``chosen`` and ``start``) in their current spelling (``speckle_size`` ->
    ``speckle.size``: :func:`stereomatch.options.normalize_options`); values unchanged."""
    import warnings

    from stereomatch.options import normalize_options

    def current(label, values):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)  # the old spellings are what is renamed
            return normalize_options(parse(label)[0], values)

    for path in paths:
        doc = json.loads(path.read_text())
        if "splits" in doc:
            for split in doc["splits"]:
                split["chosen"] = {lab: current(lab, v) for lab, v in split["chosen"].items()}
        else:
            for lab, c in doc["combos"].items():
                c.update({k: current(lab, c[k]) for k in ("chosen", "start") if k in c})
        with io.atomic_write(path, "w") as fh:
            json.dump(doc, fh, indent=1, default=list)
        print(f"wrote {path}")


def _set_rates(r: dict, scene) -> bool:
    """Set a record's time per megapixel and per gigadisparity from its seconds and its scene's
    size (:func:`_rates`, ``record``'s rule); True where they changed (a record re-timed before
    the re-timing set them kept its first run's)."""
    new = _rates(r["seconds"], scene.left.shape, r.get("ndisp", scene.ndisp))
    changed = any(r.get(k) != v for k, v in new.items())
    r.update(new)
    return changed


def _retime(split: dict, records: list, scenes: dict, rounds: int) -> None:
    """Each record's seconds measured ``rounds`` times, the records in rounds (one run each a round,
    so that a slow phase of the machine falls on all of them alike), and set to the median."""
    times = [[] for _ in records]
    for _ in range(rounds):
        for r, t in zip(records, times):
            method, c, fixed = parse(r["label"])
            s = scenes[r["scene"]]
            t.append(timed_match(s.left, s.right, method=method, cost=c, ndisp=s.ndisp,
                                 colour=s.colour if reads_colour(fixed) else None,
                                 **split["chosen"][r["label"]])[1])  # fmt: skip
    for r, t in zip(records, times):
        r["seconds"], r["retimed"] = float(np.median(t)), True


def _progress(label):
    last = [0.0]

    def report(done, planned, elapsed):
        if elapsed - last[0] >= 30:
            last[0] = elapsed
            print(f"  {label}: {done} of at most {planned} evaluations, {elapsed:.0f} s", flush=True)

    return report


def _ours(label, m, c, s, factor, values):
    method, fixed = method_of(m)
    colour = s.colour if reads_colour(fixed) else None  # the other rows match the gray views, as tuned
    res, sec = timed(match_result, s.left, s.right, method=method, cost=c, ndisp=s.ndisp, colour=colour,
                     **{**fixed, **values})  # fmt: skip
    return record(label, s, res.disparity, sec, factor, res.validity)


def _tune_side(scenes, fixed, sp):
    """The tune side's scenes as a combination reads them: with their colour views where its
    fixed options read colour (loaded again), else the gray scenes as given."""
    return protocol.load_scenes(sp.tune, WORK / "scenes", colour=True) if reads_colour(fixed) else scenes


def run_split(doc, name, combos, pandora_python, cache_dir, peers=True, reuse=None, chosen_before=None):
    """Tune ``combos`` on the split's tune side (or take ``chosen_before[label]``: a rescore),
    run them and the peers on its test side."""
    sp = protocol.split(doc, name)
    factor = {r.key: r.full_size_factor for r in sp.tune + sp.test}
    test_scenes = protocol.load_scenes(sp.test, WORK / "scenes", colour=True)
    tune_scenes = None
    print(f"## {name}: test {len(test_scenes)} scenes", flush=True)
    records, chosen, objective = [], {}, {}
    for m, c in combos:
        t0 = time.perf_counter()
        method, fixed = method_of(m)
        label = f"{m}-{c}"
        if chosen_before is not None:
            values = {k: v for k, v in chosen_before["chosen"][label].items() if k not in fixed}
            r = tuning.TuneResult(method, c, {}, {}, values, [], [], float("nan"),
                                  chosen_before["tune_objective"].get(label, float("nan")), 0)  # fmt: skip
        elif reuse is not None:  # another combination's tune-side choice (still never the test side's)
            values = dict(reuse[f"{reuse['_from']}-{c}"])
            if "paths" in values:  # MGM takes at most 8 directions
                values["paths"] = min(values["paths"], 8)
            r = tuning.TuneResult(method, c, {}, {}, values, [], [], float("nan"), float("nan"), 0)
        else:
            tune_scenes = tune_scenes or protocol.load_scenes(sp.tune, WORK / "scenes")
            r = tuning.tune(method, c, _tune_side(tune_scenes, fixed, sp), folds="none",
                            cache=cache_dir / f"{name}.jsonl", fixed=fixed, progress=_progress(label))  # fmt: skip
        chosen[label], objective[label] = {**fixed, **r.chosen}, r.objective_chosen
        for s in test_scenes:
            records.append(_ours(label, m, c, s, factor[s.name], r.chosen))
        mean = np.mean([x["bad2"] for x in records if x["label"] == label])
        print(f"  {label}: chosen {r.chosen} (tune {r.objective_chosen:.2f} %), test {mean:.2f} % "
              f"[{time.perf_counter() - t0:.0f} s]", flush=True)  # fmt: skip
    peer_chosen = {}
    for label, (m, c, opts) in (PEERS if peers else {}).items():
        for s in test_scenes:
            records.append(_ours(label, m, c, s, factor[s.name], opts))
    for label, (m, c) in (TUNED_PEERS if peers else {}).items():
        if chosen_before is not None:
            values, obj = chosen_before["peer_chosen"][label], chosen_before["tune_objective"][label]
        else:
            tune_scenes = tune_scenes or protocol.load_scenes(sp.tune, WORK / "scenes")
            r = tuning.tune(m, c, tune_scenes, folds="none", cache=cache_dir / f"{name}.jsonl",
                            progress=_progress(label))  # fmt: skip
            values, obj = r.chosen, r.objective_chosen
        peer_chosen[label], objective[label] = values, obj
        for s in test_scenes:
            records.append(_ours(label, m, c, s, factor[s.name], values))
        print(f"  {label}: chosen {values} (tune {obj:.2f} %)", flush=True)
    if pandora_python is not None:
        runs = [(label, pipeline, None) for label, pipeline in PANDORA.items()]
        if chosen_before is not None and "pandora-full-tuned" in chosen_before.get("peer_chosen", {}):
            values = chosen_before["peer_chosen"]["pandora-full-tuned"]
            obj = chosen_before["tune_objective"]["pandora-full-tuned"]
        else:
            tune_scenes = tune_scenes or protocol.load_scenes(sp.tune, WORK / "scenes")
            values, obj = tune_pandora(pandora_python, tune_scenes, cache_dir / f"{name}-pandora.jsonl",
                                       _progress("pandora-full-tuned"))  # fmt: skip
        peer_chosen["pandora-full-tuned"], objective["pandora-full-tuned"] = values, obj
        print(f"  pandora-full-tuned: chosen {values} (tune {obj:.2f} %)", flush=True)
        runs.append(("pandora-full-tuned", "full", values))
        for label, pipeline, knobs in runs:
            for sname, (d, sec) in run_pandora(pandora_python, test_scenes, pipeline, knobs).items():
                records.append(record(label, next(s for s in test_scenes if s.name == sname), d, sec, factor[sname]))
    best = {}
    for c in PAPER_COSTS:
        cands = {k: v for k, v in objective.items() if k.endswith(f"-{c}") and k.split("-")[0] in PAPER_METHODS}
        if cands:
            best[c] = min(cands, key=cands.get)
    traits = {s.name: difficulty.traits(s.left, s.right, s.gt, s.nonocc) for s in test_scenes}
    cats = {s.name: difficulty.categories(s.left, s.right, s.gt, s.nonocc) for s in test_scenes}
    return dict(name=name, description=sp.description, tune=[r.key for r in sp.tune], test=[r.key for r in sp.test],
                chosen=chosen, peer_chosen=peer_chosen, tune_objective=objective, best_paper_per_cost=best,
                categories=cats, traits=traits, records=records)  # fmt: skip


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


def leave_family_out(doc, names, labels, cache_dir, out):
    """The shipped defaults are tuned on all 21 scenes, so no test side is left to score them; the
    procedure is scored instead: each combination tuned (the same search) on all scenes but one
    family's, then run on that family's scenes, every family in turn (``tuning.tune(folds=
    "family")``; evaluations shared through the cache)."""
    refs, factor = {}, {}
    for name in names:
        sp = protocol.split(doc, name)
        refs.update({r.key: r for r in sp.tune + sp.test})
        factor.update({r.key: r.full_size_factor for r in sp.tune + sp.test})
    scenes = protocol.load_scenes(list(refs.values()), WORK / "scenes")
    by_name = {s.name: s for s in scenes}
    result = json.loads(out.read_text()) if out.exists() else {}
    for label in labels:
        method, c, fixed = parse(label)
        r = tuning.tune(method, c, scenes, folds="family", cache=cache_dir / "lofo.jsonl", fixed=fixed,
                        progress=_progress(f"{label} (leave one family out)"))  # fmt: skip
        records = []
        for f in r.folds:
            s = by_name[f["scene"]]
            res = match_result(s.left, s.right, method=method, cost=c, ndisp=s.ndisp, **fixed, **f["chosen"])
            records.append(dict(record(label, s, res.disparity, float("nan"), factor[s.name], res.validity),
                                chosen=f["chosen"]))  # fmt: skip
        result[label] = dict(scenes=list(refs), chosen_all=r.chosen, records=records)
        print(f"  {label}: leave-one-family-out mean bad-2 {np.mean([x['bad2'] for x in records]):.2f} %", flush=True)
    with io.atomic_write(out, "w") as fh:
        json.dump(result, fh, indent=1, default=list)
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
    ap.add_argument("--rounds", type=int, default=3, help="with --retime: runs per record, in rounds (the median kept)")
    ap.add_argument(
        "--current-spellings",
        action="store_true",
        help="rename our stored values' options (--out and defaults-all.json beside it) to their current spellings",
    )
    ap.add_argument(
        "--recompute-rates",
        action="store_true",
        help="set every record's time per megapixel and per gigadisparity of an existing --out file from its seconds",
    )
    ap.add_argument(
        "--merge",
        action="store_true",
        help="add the --only combinations to an existing --out file, replacing their earlier records (no peers; "
        "marked as a later run)",
    )
    ap.add_argument(
        "--lofo",
        metavar="LABELS",
        help="instead: the shipped defaults' procedure out of sample: each LABEL tuned on every scene of the splits "
        "but one family, scored on that family (benchmarks/results/lofo.json)",
    )
    ap.add_argument(
        "--tune-peers",
        action="store_true",
        help="tune the peers (SGBM, Pandora's full pipeline) on the tune sides of an existing --out file and store "
        "their choices, without running the test sides (--rescore does that)",
    )
    ap.add_argument(
        "--rescore",
        action="store_true",
        help="run every combination and peer of an existing --out file again on the test sides with its stored "
        "tune-side values (no tuning; every metric, timed; peers not yet tuned there are tuned on the tune side)",
    )
    ap.add_argument(
        "--choose-only",
        action="store_true",
        help="with --merge: tune on the tune sides and store the choices, without running the test sides",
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

    def pandora():
        """Pandora's interpreter for the modes that run it (its environment built on first use),
        or None with --no-pandora."""
        return None if args.no_pandora else ensure_pandora(args.pandora_venv)

    cache_dir = WORK / "protocol-cache"
    cache_dir.mkdir(parents=True, exist_ok=True)
    if args.lofo:
        return leave_family_out(doc, args.splits, args.lofo.split(","), cache_dir, args.out.with_name("lofo.json"))
    if args.tune_peers:
        result = json.loads(args.out.read_text())
        for split in result["splits"]:
            if split["name"] not in args.splits:
                continue
            scenes = protocol.load_scenes(protocol.split(doc, split["name"]).tune, WORK / "scenes")
            peer_chosen = split.setdefault("peer_chosen", {})
            for label, (m, c) in TUNED_PEERS.items():
                r = tuning.tune(m, c, scenes, folds="none", cache=cache_dir / f"{split['name']}.jsonl",
                                progress=_progress(label))  # fmt: skip
                peer_chosen[label], split["tune_objective"][label] = r.chosen, r.objective_chosen
                print(f"  {split['name']} {label}: {r.chosen} (tune {r.objective_chosen:.2f} %)", flush=True)
            if (python := pandora()) is not None:
                values, obj = tune_pandora(python, scenes, cache_dir / f"{split['name']}-pandora.jsonl",
                                           _progress("pandora-full-tuned"))  # fmt: skip
                peer_chosen["pandora-full-tuned"], split["tune_objective"]["pandora-full-tuned"] = values, obj
                print(f"  {split['name']} pandora-full-tuned: {values} (tune {obj:.2f} %)", flush=True)
            fresh = json.loads(args.out.read_text())  # another run may have merged meanwhile: keep its records
            for other in fresh["splits"]:
                if other["name"] == split["name"]:
                    other.setdefault("peer_chosen", {}).update(peer_chosen)
                    other["tune_objective"].update({k: split["tune_objective"][k] for k in peer_chosen})
            with io.atomic_write(args.out, "w") as fh:
                json.dump(fresh, fh, indent=1, default=list)
            result = fresh
        return None
    if args.rescore:  # the same choices, every metric, timed again (a quiet machine)
        result = json.loads(args.out.read_text())
        for i, split in enumerate(result["splits"]):
            if split["name"] not in args.splits:
                continue
            labels = [lab for lab in split["chosen"] if not args.only or lab in {f"{m}-{c}" for m, c in combos}]
            before = dict(chosen=split["chosen"], tune_objective=split["tune_objective"],
                          peer_chosen=split.get("peer_chosen", {}))  # fmt: skip
            later = {r["label"] for r in split["records"] if r.get("later_run")}
            new = run_split(doc, split["name"], [tuple(lab.rsplit("-", 1)) for lab in labels],
                            None if args.only else pandora(), cache_dir,
                            peers=not args.only, chosen_before=before)  # fmt: skip
            for r in new["records"]:
                if args.only and r["label"] in later:  # a full rescore is one run
                    r["later_run"] = True
            if args.only:  # only those combinations' records are replaced
                new["records"] = [r for r in split["records"] if r["label"] not in labels] + new["records"]
                new["peer_chosen"] = before["peer_chosen"]
                new["tune_objective"] = {**split["tune_objective"], **new["tune_objective"]}
                new["best_paper_per_cost"] = split["best_paper_per_cost"]
            new["chosen"] = split["chosen"]
            result["splits"][i] = new
            with io.atomic_write(args.out, "w") as fh:  # after each split: a killed run keeps the first
                json.dump(result, fh, indent=1, default=list)
        print(f"rescored {args.out}; render it with: make docs")
        return None
    cache_dir = WORK / "protocol-cache"
    cache_dir.mkdir(parents=True, exist_ok=True)
    if args.defaults:
        return choose_defaults(doc, args.splits, combos, cache_dir, args.out.with_name("defaults-all.json"))
    if args.current_spellings:
        return _current_spellings(args.out, args.out.with_name("defaults-all.json"))
    if args.retime or args.recompute_rates:
        result = json.loads(args.out.read_text())
        labels = {f"{m}-{c}" for m, c in combos}
        for split in result["splits"]:
            if split["name"] not in args.splits:
                continue
            test = protocol.split(doc, split["name"]).test
            scenes = {s.name: s for s in protocol.load_scenes(test, WORK / "scenes", colour=True)}
            if args.retime:  # the seconds of a run that shared the machine, measured again alone
                _retime(split, [r for r in split["records"] if r["label"] in labels], scenes, args.rounds)
                print(f"  {split['name']}: re-timed {sorted(labels)} ({args.rounds} rounds)", flush=True)
            fixed_rates = sum(_set_rates(r, scenes[r["scene"]]) for r in split["records"] if "seconds" in r)
            print(
                f"  {split['name']}: {fixed_rates} records' time per MP and per GD set from their seconds", flush=True
            )
        with io.atomic_write(args.out, "w") as fh:
            json.dump(result, fh, indent=1, default=list)
        return None
    if args.merge and args.choose_only:  # the tune side alone; --rescore then runs the test side
        for name in args.splits:
            scenes = protocol.load_scenes(protocol.split(doc, name).tune, WORK / "scenes")
            chosen, objective = {}, {}
            for m, c in combos:
                method, fixed = method_of(m)
                side = _tune_side(scenes, fixed, protocol.split(doc, name))
                r = tuning.tune(method, c, side, folds="none", cache=cache_dir / f"{name}.jsonl", fixed=fixed,
                                progress=_progress(f"{m}-{c}"))  # fmt: skip
                chosen[f"{m}-{c}"], objective[f"{m}-{c}"] = {**fixed, **r.chosen}, r.objective_chosen
                print(f"  {name} {m}-{c}: chosen {r.chosen} (tune {r.objective_chosen:.2f} %)", flush=True)
            result = json.loads(args.out.read_text())  # read late: another run may have written meanwhile
            for split in result["splits"]:
                if split["name"] == name:
                    split["chosen"].update(chosen)
                    split["tune_objective"].update(objective)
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
        splits=[run_split(doc, n, combos, pandora(), cache_dir) for n in args.splits],
    )  # fmt: skip
    with io.atomic_write(args.out, "w") as fh:
        json.dump(result, fh, indent=1, default=list)
    print(f"wrote {args.out}; render it with: make docs")


if __name__ == "__main__":
    main()
