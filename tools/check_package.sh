#!/usr/bin/env bash
# The package as a user installs it: build the wheel and the sdist, check them with twine, install
# the wheel into a fresh virtual environment (dependencies from environment.lock, with hashes)
# and run its console script there. Used by `make package` and CI.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${VENV:-.venv}"
case "$VENV" in /*) ;; *) VENV="$PWD/$VENV" ;; esac  # absolute: the checks below run in $out
PY="$VENV/bin/python"
out=build/package
rm -rf "$out" && mkdir -p "$out"
"$PY" -m build --no-isolation --outdir "$out/dist" . >"$out/build.log" 2>&1 || { tail -20 "$out/build.log"; exit 1; }
"$PY" -m twine check --strict "$out"/dist/*
"$PY" -m venv "$out/venv"
"$out/venv/bin/python" -m pip install --quiet --require-hashes -r environment.lock 2>&1 | grep -v "WARNING: Location" || true
"$out/venv/bin/python" -m pip install --quiet --no-deps "$out"/dist/*.whl
cd "$out"  # away from the source tree: the installed wheel, not src/, is what runs
venv/bin/stereomatch --version
venv/bin/stereomatch methods | head -3
venv/bin/python -c "import stereomatch, sys; assert 'site-packages' in stereomatch.__file__, stereomatch.__file__"
# The wheel alone: only its own dependencies (at the lock's versions), none of the workflow's, and
# the commands that need no workflow run (plan on the shipped config, tune on a protocol's side).
grep -E '^[A-Za-z0-9_.-]+==[^ ]+' ../../environment.lock | sed 's/ .*//' > constraints.txt
"$PY" -m venv bare
bare/bin/python -m pip install --quiet -c constraints.txt dist/*.whl 2>&1 | grep -v "WARNING: Location" || true
if bare/bin/python -c "import snakemake" 2>/dev/null; then echo "the bare venv has snakemake: not a wheel-only test"; exit 1; fi
bare/bin/stereomatch plan --configfile ../../config/config.yaml --schema ../../workflow/schemas/config.schema.yaml \
    --base /nonexistent >/dev/null
mkdir -p proto/config && cat > proto/config/protocol.yaml <<'YAML'
sets:
  gen-a: {dataset: synthetic, scenes: [slanted, occlusion], width: 64, height: 48, ndisp: 12}
  gen-b: {dataset: synthetic, scenes: [lowtexture], width: 64, height: 48, ndisp: 12}
splits:
  a-to-b: {tune: [gen-a], test: [gen-b]}
YAML
bare/bin/stereomatch tune --method bm --cost sad --split a-to-b --protocol proto/config/protocol.yaml \
    --work proto/work --rounds 1 --folds none >/dev/null
echo "package OK: $(ls dist); the wheel alone runs plan and tune --split"
