rule fetch_scene:
    input:
        fetch_inputs,
    output:
        scene=directory("resources/scenes/{dataset}/{scene}"),
    log:
        "logs/fetch_scene/{dataset}/{scene}.log",
    retries: 0
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        files=job_files,
        values=job_params(
            fetch=fetch_params,
        ),
    shell:
        worker_shell("fetch_scene")


rule preprocess_scene:
    input:
        scene="resources/scenes/{dataset}/{scene}",
    output:
        pair="resources/preprocessed/{dataset}/{scene}.npz",
    log:
        "logs/preprocess_scene/{dataset}/{scene}.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        files=job_files,
        values=job_params(
            scale=scene_scale,
            ndisp=scene_ndisp,
            disparity_range=scene_disparity_range,
        ),
    shell:
        worker_shell("preprocess_scene")
