# Read by every `snakemake` run of this workflow (Snakemake's workflow-specific profile: it is
# found beside the top-level Snakefile, and its values override those of a --profile, so only
# settings right for local and cluster runs alike belong here).
rerun-incomplete: true
# The greedy job selector: no job here uses temp files or priorities, which is what the default
# ILP selector optimises, and the ILP one runs a CBC solver process per scheduling round
# (5-scene bench, 145 jobs: 2.3 core-s of CPU and ~1.5 s of wall per run).
scheduler: greedy
