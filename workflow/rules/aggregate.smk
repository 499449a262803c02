rule make_scores_table:
    input:
        scores=all_scores,
    output:
        table=report(
            "results/tables/scores.csv",
            caption="../report/scores.rst",
            category="Tables",
        ),
    log:
        "logs/make_scores_table.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        values=job_params(),
        files=job_files,
    shell:
        worker_shell("make_scores_table")


rule make_table3:
    input:
        scores="results/tables/scores.csv",
        paper=PAPER_TABLE3,
    output:
        csv="results/tables/table3.csv",
        md=report(
            "results/tables/table3.md",
            caption="../report/table3.rst",
            category="Tables",
        ),
        tex="results/tables/table3.tex",
    log:
        "logs/make_table3.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        values=job_params(),
        files=job_files,
    shell:
        worker_shell("make_table3")


rule make_table2:
    input:
        scores="results/tables/scores.csv",
    output:
        csv=report(
            "results/tables/table2.csv",
            caption="../report/table2.rst",
            category="Tables",
        ),
    log:
        "logs/make_table2.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        values=job_params(),
        files=job_files,
    shell:
        worker_shell("make_table2")


rule check_claims:
    input:
        scores="results/tables/scores.csv",
    output:
        md=report(
            "results/claims.md", caption="../report/claims.rst", category="Claims"
        ),
    log:
        "logs/check_claims.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        values=job_params(),
        files=job_files,
    shell:
        worker_shell("check_claims")


rule plot_disparity_grid:
    input:
        maps=grid_maps,
        pair="resources/preprocessed/{dataset}/{scene}.npz",
    output:
        png=report(
            "results/figures/grids/{dataset}/{scene}/{cost}.png",
            caption="../report/grid.rst",
            category="Disparity maps",
            subcategory="{cost}",
        ),
    log:
        "logs/plot_disparity_grid/{dataset}/{scene}/{cost}.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        files=job_files,
        values=job_params(
            methods=lambda wildcards: grid_methods(wildcards.cost),
        ),
    shell:
        worker_shell("plot_disparity_grid")


rule plot_summary:
    input:
        scores="results/tables/scores.csv",
    output:
        per_image=report(
            "results/figures/accuracy_per_image.png",
            caption="../report/accuracy_per_image.rst",
            category="Figures",
        ),
        heatmap=report(
            "results/figures/corr_heatmap.png",
            caption="../report/corr_heatmap.rst",
            category="Figures",
        ),
        runtime=report(
            "results/figures/runtime_vs_accuracy.png",
            caption="../report/runtime_vs_accuracy.rst",
            category="Figures",
        ),
    log:
        "logs/plot_summary.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        values=job_params(),
        files=job_files,
    shell:
        worker_shell("plot_summary")


rule export_middeval3:
    input:
        unpack(middeval3_inputs),
    output:
        disparity="results/middeval3/{scene}/disp0{method}_{cost}.pfm",
        time="results/middeval3/{scene}/time{method}_{cost}.txt",
    log:
        "logs/export_middeval3/{scene}/{method}_{cost}.log",
    wildcard_constraints:
        method="[A-Z]+",
        cost="[A-Z]+",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        values=job_params(),
        files=job_files,
    shell:
        worker_shell("export_middeval3")


rule make_reproduction:
    input:
        scores="results/tables/scores.csv",
        paper=PAPER_TABLE3,
    output:
        md=report(
            "results/reproduction.md",
            caption="../report/reproduction.rst",
            category="Claims",
        ),
    log:
        "logs/make_reproduction.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        values=job_params(options=pipeline_config.changed_options(config)),
        files=job_files,
    shell:
        worker_shell("make_reproduction")


rule make_table1:
    input:
        scores="results/tables/scores.csv",
    output:
        csv="results/tables/table1.csv",
        md=report(
            "results/tables/table1.md",
            caption="../report/table1.rst",
            category="Tables",
        ),
    log:
        "logs/make_table1.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        files=job_files,
        values=job_params(
            urls=lambda wildcards: config["download"]["base_urls"],
        ),
    shell:
        worker_shell("make_table1")


rule make_categories:
    input:
        scores="results/tables/scores.csv",
        pairs=[f"resources/preprocessed/{key}.npz" for key in SCENES],
    output:
        table="results/tables/categories.csv",
        corr="results/tables/categories_corr.csv",
        png=report(
            "results/figures/accuracy_by_category.png",
            caption="../report/categories.rst",
            category="Figures",
        ),
    log:
        "logs/make_categories.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        files=job_files,
        values=job_params(
            scene_keys=list(SCENES),
        ),
    shell:
        worker_shell("make_categories")


rule plot_paper_summary:
    input:
        scores="results/tables/scores.csv",
        scenes=[f"resources/scenes/{key}" for key in SCENES],
    output:
        fig1=report(
            "results/figures/paper/fig1_left_images.png",
            caption="../report/fig1.rst",
            category="Paper figures",
        ),
        fig6=report(
            "results/figures/paper/fig6_correlation_ranges.png",
            caption="../report/fig6.rst",
            category="Paper figures",
        ),
        fig7=report(
            "results/figures/paper/fig7_accuracy_per_image.png",
            caption="../report/accuracy_per_image.rst",
            category="Paper figures",
        ),
    log:
        "logs/plot_paper_summary.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        files=job_files,
        values=job_params(
            scene_keys=list(SCENES),
        ),
    shell:
        worker_shell("plot_paper_summary")


rule plot_paper_figure:
    input:
        unpack(paper_figure_inputs),
    output:
        png=report(
            "results/figures/paper/fig{number}_{cost}.png",
            caption="../report/paper_figure.rst",
            category="Paper figures",
        ),
    log:
        "logs/plot_paper_figure/fig{number}_{cost}.log",
    wildcard_constraints:
        number="[345]",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        files=job_files,
        values=job_params(
            scene_keys=lambda wildcards: paper_scenes(wildcards.cost),
            methods=lambda wildcards: [
                m
                for m in registry.PAPER_METHODS
                if (m, wildcards.cost) in combinations()
            ],
        ),
    shell:
        worker_shell("plot_paper_figure")


rule make_report:
    input:
        scores="results/tables/scores.csv",
        table3="results/tables/table3.md",
        reproduction="results/reproduction.md",
        claims="results/claims.md",
        table1="results/tables/table1.md",
        table2="results/tables/table2.csv",
        protocol=protocol_table,
        key_figures=[
            "results/figures/accuracy_per_image.png",
            "results/figures/runtime_vs_accuracy.png",
            "results/figures/corr_heatmap.png",
            "results/figures/accuracy_by_category.png",
        ],
        paper_figures=lambda wildcards: [
            "results/figures/paper/fig1_left_images.png",
            *paper_figure_targets(),
            "results/figures/paper/fig6_correlation_ranges.png",
            "results/figures/paper/fig7_accuracy_per_image.png",
        ],
        grids=lambda wildcards: grid_targets(),
    output:
        html="results/report.html",
    log:
        "logs/make_report.log",
    localrule: True
    conda:
        "../envs/stereomatch.yaml"
    params:
        values=job_params(),
        files=job_files,
    shell:
        worker_shell("make_report")
