# Two commands: `make run` (set up, then run the pipeline on the embedded default config) and
# `make test` (set up, then run the test suite). Setup builds $(VENV) from environment.lock.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
CORES ?= 2

.PHONY: setup run report test lint bench bench-peers bench-pipeline bench-bp bench-strongest bench-protocol bench-confidence bench-paper test-slurm lock clean docs package

setup: $(VENV)/.installed

$(VENV)/.installed: environment.lock pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade --require-hashes -r environment.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $@

run: setup
	$(BIN)/snakemake --cores $(CORES)

# The run's HTML report (results/report.html: Table 3, the scorecard, the protocol, the figures).
report: setup
	$(BIN)/snakemake --cores $(CORES) results/report.html

test: setup
	PATH="$(abspath $(BIN)):$$PATH" $(BIN)/python -m pytest

# ruff (configured in pyproject.toml) and snakefmt, as CI runs them.
lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/snakefmt --check Snakefile workflow/

bench: setup
	$(BIN)/python benchmarks/bench_matchers.py

# The held-out comparison with CNES Pandora and OpenCV: the evaluation protocol (bench_protocol.py).
bench-peers: setup
	$(BIN)/python benchmarks/bench_protocol.py

# The confidence measures' sparsification AUCs on the protocol's test sides (confidence.json).
bench-confidence: setup
	$(BIN)/python benchmarks/bench_confidence.py

# The pipeline on ../shared/data/middlebury-q (or SCENES=DIR): wall, matcher seconds, efficiency;
# COPIES=3 runs each scene three times under three names (15 Q scenes, 270 maps).
SCENES ?= ../shared/data/middlebury-q
COPIES ?= 1
bench-pipeline: setup
	$(BIN)/python benchmarks/bench_pipeline.py --scenes $(SCENES) --cores $(CORES) --copies $(COPIES)

# BP's peak memory at 1.5 MP, its speed beside cv2.StereoSGBM, and its time from Q to 2x size.
bench-bp: setup
	$(BIN)/python benchmarks/bench_bp.py

# The strongest combinations beside cv2.StereoSGBM (Motorcycle) and their peak memory at 1.5 MP.
bench-strongest: setup
	$(BIN)/python benchmarks/bench_strongest.py

# A real single-node SLURM cluster (root; installs slurm-wlm and munge when missing), a tiny
# config through profiles/slurm, then the daemons it started are stopped. Not part of `make test`.
test-slurm: setup
	bash tests/slurm/run.sh

# Wheel + sdist, twine check, the wheel installed in a fresh venv runs (CI runs it).
package: setup
	VENV=$(VENV) bash tools/check_package.sh

# The evaluation protocol (config/protocol.yaml) end to end: tune on each split's tune side, test
# on its test side beside OpenCV and Pandora (built in benchmarks_out/pandora-venv on first use).
bench-protocol: setup
	$(BIN)/python benchmarks/bench_protocol.py

# The paper's design on the 21 real scenes of ../shared (benchmarks/results/paper-real/README.md).
SHARED ?= ../shared/data
bench-paper: setup
	rm -rf benchmarks_out/paper-real && mkdir -p benchmarks_out/paper-real/scenes
	for d in $(SHARED)/middlebury-q/*/ $(SHARED)/middlebury-2005-2006/*/; do ln -s "$$(cd "$$d" && pwd)" benchmarks_out/paper-real/scenes/; done
	cp Snakefile benchmarks_out/paper-real/ && cp -r workflow config profiles benchmarks_out/paper-real/
	cd benchmarks_out/paper-real && $(abspath $(BIN))/snakemake --cores $(CORES) --configfile $(abspath benchmarks/paper-real.yaml)
	cp benchmarks_out/paper-real/results/reproduction.md benchmarks_out/paper-real/results/claims.md benchmarks_out/paper-real/results/tables/table3.md benchmarks/results/paper-real/

# Regenerate every generated table and figure of README.md and docs/ from its source file.
docs: setup
	$(BIN)/python tools/update_docs.py

# Regenerate the pinned lock from requirements.in (needs uv: pip install uv).
lock:
	uv pip compile requirements.in --generate-hashes --python-version 3.11 -o environment.lock

clean:
	rm -rf results resources .snakemake report.html
