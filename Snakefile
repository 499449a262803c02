from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/worker.smk"
include: "workflow/rules/scenes.smk"
include: "workflow/rules/match.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/targets.smk"


rule all:
    default_target: True
    input:
        final_targets(),
