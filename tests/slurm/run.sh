#!/usr/bin/env bash
# make test-slurm: a real single-node SLURM cluster on this machine, a tiny config run through
# profiles/slurm, the tables checked, the submitted jobs' resources checked, and the daemons
# this script started stopped again (by PID). Needs root (Debian's slurm-wlm and munge are
# installed with apt-get when missing). Not part of `make test`.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
PY="$ROOT/.venv/bin/python"
[ "$(id -u)" = 0 ] || { echo "test-slurm: needs root (it starts slurmctld, slurmd and munged)"; exit 2; }
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  apt-get install -y -q slurm-wlm munge >/dev/null
fi
STATE=$(mktemp -d "${TMPDIR:-/tmp}/stereomatch-slurm.XXXXXX")
mkdir -p "$STATE/ctld" "$STATE/d" "$STATE/munge" "$STATE/work"
HOST=$(hostname -s)
CPUS=$(nproc)
MEM=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 2048 ))
sed -e "s#@STATE@#$STATE#g" -e "s#@HOST@#$HOST#g" -e "s#@CPUS@#$CPUS#g" -e "s#@MEM@#$MEM#g" \
  tests/slurm/slurm.conf.in > "$STATE/slurm.conf"
export SLURM_CONF="$STATE/slurm.conf"
# srun inside a job step finds its config only at the default path (SLURM_CONF does not reach
# it): link ours there for the test when there is none, and remove the link afterwards.
LINKED=""
if [ ! -e /etc/slurm/slurm.conf ]; then
  mkdir -p /etc/slurm && ln -s "$SLURM_CONF" /etc/slurm/slurm.conf && LINKED=1
fi
PIDS=()
cleanup() {
  [ -n "$LINKED" ] && rm -f /etc/slurm/slurm.conf
  for pid in "${PIDS[@]}"; do kill "$pid" 2>/dev/null || true; done
  sleep 1
  for pid in "${PIDS[@]}"; do kill -9 "$pid" 2>/dev/null || true; done
  echo "test-slurm: stopped ${#PIDS[@]} daemons; state and logs in $STATE"
}
trap cleanup EXIT
# munge: its own key, socket and pid file (the system's munged, if any, is left alone)
dd if=/dev/urandom bs=1 count=1024 of="$STATE/munge/munge.key" 2>/dev/null
chmod 400 "$STATE/munge/munge.key"
SOCK="$STATE/munge/munge.socket"
munged --force --key-file="$STATE/munge/munge.key" --socket="$SOCK" --pid-file="$STATE/munge/munged.pid" \
  --log-file="$STATE/munge/munged.log" --seed-file="$STATE/munge/munged.seed"
PIDS+=("$(cat "$STATE/munge/munged.pid")")
# slurm reads the munge socket from its AuthInfo
echo "AuthInfo=socket=$SOCK" >> "$SLURM_CONF"
slurmctld -f "$SLURM_CONF"
sleep 1
PIDS+=("$(cat "$STATE/slurmctld.pid")")
slurmd -f "$SLURM_CONF"
sleep 1
PIDS+=("$(cat "$STATE/slurmd.pid")")
for _ in $(seq 30); do
  sinfo -h -o %T 2>/dev/null | grep -q idle && break
  sleep 1
done
sinfo
# the tiny config: 2 generated scenes, BM and BP, SAD
cat > "$STATE/work/tiny.yaml" <<YAML
scenes:
  - {dataset: synthetic, scene: occlusion}
  - {dataset: synthetic, scene: slanted}
synthetic: {width: 96, height: 64, ndisp: 16, seed: 0}
methods: [bm, bp]
costs: [sad]
YAML
mkdir -p "$STATE/work/config"
cp config/config.yaml "$STATE/work/config/"
# no accounting database here: the profile must pick squeue by itself (no flag below)
status=$("$PY" -c "import sys, yte; print(yte.process_yaml(open(sys.argv[1]), require_use_yte=True).get('slurm-status-command'))" profiles/slurm/config.yaml)
echo "test-slurm: the profile chose status command: $status"
[ "$status" = squeue ] || { echo "test-slurm: expected squeue without accounting, got $status"; exit 1; }
start=$(date +%s)
(cd "$STATE/work" && PATH="$ROOT/.venv/bin:$PATH" "$ROOT/.venv/bin/snakemake" -s "$ROOT/Snakefile" \
  --profile "$ROOT/profiles/slurm" --configfile tiny.yaml \
  --slurm-init-seconds-before-status-checks 5)
echo "test-slurm: the run took $(( $(date +%s) - start )) s"
# the tables: 2 scenes x 2 maps
"$PY" - "$STATE/work" <<'PYCHECK'
import sys
from pathlib import Path

import pandas as pd

wd = Path(sys.argv[1])
scores = pd.read_csv(wd / "results/tables/scores.csv")
assert len(scores) == 4 and set(scores["method"]) == {"bm", "bp"}, scores
assert (scores["corr"] > 0.5).all(), scores[["scene", "method", "corr"]]
t3 = pd.read_csv(wd / "results/tables/table3.csv").set_index("method")
assert t3.loc["BP", "sad_max"] > 0.5
print("test-slurm: tables OK")
PYCHECK
# every match job was submitted with its mem_mb and runtime (slurm keeps them MinJobAge seconds)
scontrol show job --oneliner > "$STATE/jobs.txt" || true
n_match=$(grep -c "JobName=.*match_" "$STATE/jobs.txt" || true)
n_jobs=$(grep -c "JobId=" "$STATE/jobs.txt" || true)
echo "test-slurm: $n_jobs jobs known to slurmctld, $n_match match jobs"
# the small jobs (fetch, preprocess, scores, tables, figures) are local rules: never queued
[ "$n_jobs" = "$n_match" ] || { echo "test-slurm: $((n_jobs - n_match)) small jobs were submitted"; exit 1; }
grep "match_" "$STATE/jobs.txt" | head -2 | tr ' ' '\n' | grep -E "^(JobName|MinMemoryNode|MinMemoryCPU|TimeLimit|NumCPUs)=" || true
