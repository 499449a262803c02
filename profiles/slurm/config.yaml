# SLURM cluster: snakemake --profile profiles/slurm
# Needs snakemake-executor-plugin-slurm (in environment.lock). Every match job requests the
# mem_mb and runtime that workflow/rules/common.smk estimates from H x W x ndisp and the method;
# the small jobs are local rules. Partition and account: the cluster's defaults (the plugin asks
# SLURM for the default partition); choose others with
#   --default-resources slurm_partition=NAME slurm_account=NAME
# Without an accounting database add --slurm-status-command squeue (sacct would hang).
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
keep-going: true
retries: 1
default-resources:
  mem_mb: 2000
  runtime: 30
  cpus_per_task: 1
set-threads:
  fetch_scene: 1
