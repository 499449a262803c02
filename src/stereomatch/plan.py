"""A time and memory estimate for a pipeline config before it runs (``stereomatch plan``).

From each method's resource model (:attr:`stereomatch.spec.MethodSpec.seconds_per_gd`, core
seconds per 1e9 H·W·ndisp, with the steps' models: :func:`stereomatch.registry.seconds_needed`;
its memory: :func:`stereomatch.registry.memory_needed`) and the scenes' working sizes (generated
scenes: their configured size; downloaded ones: the dataset's largest full size times the scale,
so the estimate errs high), plus the fixed cost of a job measured on the 2-core reference
machine (``make bench-pipeline``): :data:`MATCH_JOB_S` per match job, :data:`SCORE_JOB_S` per
scoring job (one per scene x method), :data:`SCENE_JOB_S` per scene (fetch, preprocess),
:data:`AGGREGATE_S` for the start and for the tables and figures at the end. Jobs forked from
the workflow's worker (the default) cost a tenth of jobs in fresh processes (``worker: false``,
or a cluster: :data:`PROCESS_COSTS`).
"""

from __future__ import annotations

from collections.abc import Mapping

__all__ = ["estimate", "plan_text", "merge_configs"]
__all__ += ["MATCH_JOB_S", "SCORE_JOB_S", "SCENE_JOB_S", "AGGREGATE_S", "WORKER_COSTS", "PROCESS_COSTS"]
__all__ += ["PROCESS_BYTES"]

#: Measured fixed cost per job, jobs forked from the worker, --cores 2 (MiddEval3 Q scenes: the
#: overhead in core-s, wall x cores - matcher seconds, was 23 for 5 scenes and 56 for 15, i.e.
#: 3.3 per scene + 7): a match job 0.05 s above the matcher's own time plus ~0.04 s of
#: Snakemake's between jobs, a scoring job (a scene x method, its 3 maps) 0.19 s, fetch +
#: preprocess of a scene 0.5 s, and the start (Snakemake, the worker) with the aggregates
#: (tables, figures) 7 s of core time.
MATCH_JOB_S = 0.09
SCORE_JOB_S = 0.19
SCENE_JOB_S = 0.5
AGGREGATE_S = 7.0
WORKER_COSTS = dict(match=MATCH_JOB_S, score=SCORE_JOB_S, scene=SCENE_JOB_S, aggregate=AGGREGATE_S)
#: The same with a fresh Python per job (interpreter, imports, numba's start-up: ~0.9 s each).
PROCESS_COSTS = dict(match=0.87, score=0.7, scene=1.5, aggregate=25.0)
#: Resident bytes of a job before its pair: the interpreter, numpy, OpenCV, numba and the loaded
#: kernels (VmRSS after a small sgm-census match: 0.25 GiB on the reference machine).
PROCESS_BYTES = 270 * 2**20


def estimate(cfg: Mapping, cores: int = 2) -> dict:
    """Estimated jobs and seconds of a pipeline config checked by :func:`stereomatch.pipeline_config.check`.

    Returns
    -------
    dict with ``per_method`` (method -> dict(jobs, matcher_s, peak_bytes: the largest job's
    peak resident memory, :func:`stereomatch.registry.memory_needed` plus
    :data:`PROCESS_BYTES`)), ``jobs``, ``matcher_s`` (core seconds of the matchers), ``core_s``
    (all jobs), and ``wall_s`` (``core_s / cores``).
    """
    from .pipeline_config import combinations, job_options, working_size
    from .registry import check_options, memory_needed, seconds_needed

    per = {m: dict(jobs=0, matcher_s=0.0, peak_bytes=0) for m in cfg["methods"]}
    scenes = [
        dict(e, scale=float(e.get("scale", cfg["scales"].get(e["dataset"], cfg["scale"])))) for e in cfg["scenes"]
    ]
    values = {(m, c): check_options(m, job_options(cfg, m, c), cost=c) for m, c in combinations(cfg)}
    for entry in scenes:
        h, w, nd = working_size(entry, cfg)
        for (m, c), v in values.items():  # the method with its aggregation and refinement steps
            per[m]["jobs"] += 1
            per[m]["matcher_s"] += seconds_needed(m, v, h, w, nd, c)
            per[m]["peak_bytes"] = max(per[m]["peak_bytes"], memory_needed(m, v, h, w, nd, c) + PROCESS_BYTES)
    jobs = sum(v["jobs"] for v in per.values())
    matcher = sum(v["matcher_s"] for v in per.values())
    cost = WORKER_COSTS if cfg.get("worker", True) else PROCESS_COSTS
    scoring = len(scenes) * sum(1 for v in per.values() if v["jobs"])
    core = matcher + jobs * cost["match"] + scoring * cost["score"] + len(scenes) * cost["scene"] + cost["aggregate"]
    return dict(per_method=per, jobs=jobs, matcher_s=matcher, core_s=core, wall_s=core / max(1, cores),
                scenes=len(scenes), cores=cores)  # fmt: skip


def _fmt(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def plan_text(est: dict) -> str:
    """The estimate as a small table (``stereomatch plan``)."""
    from .memory import format_bytes

    lines = [f"{est['scenes']} scenes, {est['jobs']} maps, --cores {est['cores']}", "",
             "| method | maps | matcher core time | peak memory of its largest job |", "|---|---|---|---|"]  # fmt: skip
    for m, v in est["per_method"].items():
        peak = format_bytes(v["peak_bytes"]) if v["jobs"] else "—"
        lines.append(f"| {m} | {v['jobs']} | {_fmt(v['matcher_s'])} | {peak} |")
    lines += [
        "",
        f"matchers {_fmt(est['matcher_s'])} of core time; with the fixed cost of every job "
        f"{_fmt(est['core_s'])}; estimated wall time {_fmt(est['wall_s'])} "
        f"(efficiency {est['matcher_s'] / max(est['core_s'], 1e-9):.2f}).",
    ]
    return "\n".join(lines) + "\n"


def merge_configs(*configs: Mapping) -> dict:
    """Later configs over earlier ones, key by key (nested mappings merged, lists replaced), as
    Snakemake merges ``--configfile`` over the Snakefile's config."""
    out: dict = {}
    for cfg in configs:
        for k, v in (cfg or {}).items():
            if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
                out[k] = merge_configs(out[k], v)
            else:
                out[k] = v
    return out
