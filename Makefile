# Front door. `make reproduce` runs the whole study on a fresh Debian 12 machine (Python env from the
# pins, LIGGGHTS built from Debian's source package with our patches and capillary model, the DAG).
# `make test` runs the test suite (what CI runs).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
CORES  ?= 2
STAMP  := $(VENV)/.installed
# the study's saved state (ftmodes.study_state): restored before `make reproduce` runs, saved by `make save-state`
STATE  := study-state

.PHONY: env liggghts liggghts-path reproduce quick test lint report bench clean-quick save-state restore-state

$(STAMP): envs/requirements.txt pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check -r envs/requirements.txt
	$(BIN)/pip install --quiet --disable-pip-version-check --no-deps -e .
	touch $@

env: $(STAMP)

liggghts:
	bash envs/liggghts/build.sh

# Prints the absolute path of the binary and nothing else (use with `make -s`).
liggghts-path:
	@bash envs/liggghts/build.sh --print-path

# The solver path first, in a call of its own: after a recipe change Snakemake 9 runs only the rebuild and
# leaves the jobs downstream of the ancient() solver input for the next call (snakemake/snakemake#4166).
reproduce: env liggghts restore-state
	$(BIN)/snakemake --cores 1 results/solver/liggghts.path
	$(BIN)/snakemake --cores $(CORES)
	$(BIN)/snakemake --cores $(CORES) --report results/report.html

quick: env liggghts
	$(BIN)/snakemake --cores 1 --configfile config/quick.yaml -- results/quick/solver/liggghts.path
	$(BIN)/snakemake --cores $(CORES) --configfile config/quick.yaml
	$(BIN)/snakemake --cores $(CORES) --configfile config/quick.yaml --report results/quick/report.html

# Restore the committed study state into results/ (never over newer work), so that only unfinished work runs.
restore-state: env
	$(BIN)/python -m ftmodes.study_state restore --state-dir $(STATE) --results results

# Save results/ into study-state/ (only the latest state of each run; unchanged archives are not rewritten).
save-state: env
	$(BIN)/python -m ftmodes.study_state save --results results --state-dir $(STATE)
	$(BIN)/python -m ftmodes.study_state show --state-dir $(STATE)

report: env
	$(BIN)/snakemake --cores $(CORES) --report results/report.html

lint: env
	$(BIN)/snakemake --lint

test: env liggghts
	$(BIN)/python -m pytest -ra

bench: env liggghts
	for b in bench/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean-quick:
	rm -rf results/quick
