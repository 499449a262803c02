# One match rule per method (match_bm, match_bmdp, ...), so that `--forcerun match_bp` reruns
# BP's jobs only and a change of config["options"]["bp"] (a params change) reruns only those.
for _method in METHODS:

    rule:
        name:
            f"match_{_method}"
        input:
            pair="resources/preprocessed/{dataset}/{scene}.npz",
        output:
            disparity=f"results/disparity/{{dataset}}/{{scene}}/{_method}-{{cost}}.pfm",
            runtime=f"results/disparity/{{dataset}}/{{scene}}/{_method}-{{cost}}.json",
        log:
            f"logs/match/{{dataset}}/{{scene}}/{_method}-{{cost}}.log",
        benchmark:
            f"results/benchmarks/{{dataset}}/{{scene}}/{_method}-{{cost}}.tsv"
        conda:
            "../envs/stereomatch.yaml"
        threads: config["threads_per_job"]
        resources:
            mem_mb=match_mem_mb(_method),
            runtime=match_runtime(_method),
        params:
            name=f"match_{_method}",
            files=job_files,
            values=job_params(
                method=_method,
                options=method_params(_method),
            ),
        shell:
            worker_shell("match_pair", named=True)


# Scoring: one job per scene x method for all its costs (a handful of milliseconds per map, so a
# job per map would mostly be job overhead); `--forcerun score_<method>` rescores that method.
for _method in METHODS:
    _costs = [c for _, c in combinations([_method])]
    if not _costs:
        continue

    rule:
        name:
            f"score_{_method}"
        input:
            maps=[
                f"results/disparity/{{dataset}}/{{scene}}/{_method}-{c}.pfm"
                for c in _costs
            ],
            runtimes=[
                f"results/disparity/{{dataset}}/{{scene}}/{_method}-{c}.json"
                for c in _costs
            ],
            benchmarks=[
                f"results/benchmarks/{{dataset}}/{{scene}}/{_method}-{c}.tsv"
                for c in _costs
            ],
            pair="resources/preprocessed/{dataset}/{scene}.npz",
        output:
            scores=[
                f"results/scores/{{dataset}}/{{scene}}/{_method}-{c}.json"
                for c in _costs
            ],
        log:
            f"logs/score/{{dataset}}/{{scene}}/{_method}.log",
        localrule: True
        conda:
            "../envs/stereomatch.yaml"
        params:
            name=f"score_{_method}",
            files=job_files,
            values=job_params(
                method=_method,
                costs=_costs,
                variant=scene_variant,
            ),
        shell:
            worker_shell("score_disparity", named=True)
