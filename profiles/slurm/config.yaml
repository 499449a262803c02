# SLURM cluster: snakemake --profile profiles/slurm
# Needs snakemake-executor-plugin-slurm (in environment.lock). Every match job requests the
# mem_mb and runtime that workflow/rules/common.smk estimates from H x W x ndisp and the method;
# the small jobs are local rules. Partition and account: the cluster's defaults (the plugin asks
# SLURM for the default partition); choose others with
#   --default-resources slurm_partition=NAME slurm_account=NAME
# Job status: `sacct` where the cluster keeps accounting, `squeue` where `scontrol show config`
# says AccountingStorageType=accounting_storage/none (sacct has nothing to answer there and the
# plugin would wait on it). The check below runs once when the profile is read; a flag on the
# command line (--slurm-status-command ...) still wins. squeue forgets a job MinJobAge seconds
# after it ends: keep MinJobAge >= 120 s on such a cluster.
__use_yte__: true
__definitions__:
  - |
    def _status_command():
        import subprocess
        try:
            out = subprocess.run(["scontrol", "show", "config"], capture_output=True, text=True,
                                 timeout=10).stdout
        except (OSError, subprocess.TimeoutExpired):
            return None  # no SLURM client here (a dry run on a laptop): the plugin's default
        for line in out.splitlines():
            key, _, value = line.partition("=")
            if key.strip() == "AccountingStorageType":
                return "squeue" if value.strip() in ("accounting_storage/none", "(null)", "") else "sacct"
        return None
__variables__:
  status_command: ?_status_command()
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
keep-going: true
retries: 1
?if status_command is not None:
  slurm-status-command: ?status_command
default-resources:
  mem_mb: 2000
  runtime: 30
  cpus_per_task: 1
set-threads:
  fetch_scene: 1
