# Two commands do everything on a fresh machine with Python 3.10+: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MPLBACKEND := Agg

.PHONY: install demo test bench figures clean mutants

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[solvers,distributed,test]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/elmap-cvx demo --out paper_figures

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_fit.py
	$(BIN)/python benchmarks/bench_components.py
	$(BIN)/python benchmarks/bench_constrained.py
	$(BIN)/python benchmarks/bench_certificate.py
	$(BIN)/python benchmarks/bench_replanning.py
	$(BIN)/python benchmarks/bench_robot.py
	$(BIN)/python benchmarks/bench_acceleration.py --skip-large --out benchmarks/results_acceleration_small.md

figures: $(STAMP)
	$(BIN)/python experiments/reproduce_all.py

# Mutation testing (issue 18, tests/MUTANTS.md); not part of `make test`. mutmut 3 (configured in
# setup.cfg) mutates a copy of the committed HEAD in MUTANTS_DIR (never this work tree), beside this
# checkout's shared/ data. MUTANTS: which mutants, as mutmut name patterns (default: all 7387 mutants of the
# selected modules: hours on 2 cores, so run a few modules at a time), e.g.
#   make mutants MUTANTS="elmap_cvx.metrics.* elmap_cvx.constraints.*"
MUTANTS_DIR ?= /tmp/elmap_cvx-mutants
MUTANTS ?=
MUTANTS_JOBS ?= 2
mutants: $(STAMP)
	$(BIN)/python -m pip install --quiet "mutmut>=3.10,<4"
	@case "$(abspath $(MUTANTS_DIR))/" in "$(CURDIR)/"*) echo "MUTANTS_DIR must lie outside this checkout"; exit 1;; esac
	rm -rf $(MUTANTS_DIR) && mkdir -p $(MUTANTS_DIR)
	git archive HEAD | tar -x -C $(MUTANTS_DIR)
	if [ -d ../shared ]; then ln -s $(abspath ../shared) $(MUTANTS_DIR)/shared; fi
	cd $(MUTANTS_DIR) && $(abspath $(BIN))/mutmut run --max-children $(MUTANTS_JOBS) $(foreach m,$(MUTANTS),'$(m)')
	@echo "mutants per module and status (killed / survived / not checked ...):"
	@cd $(MUTANTS_DIR) && $(abspath $(BIN))/mutmut results --all true | \
		awk -F': ' '{n = $$1; sub(/^ +/, "", n); sub(/\.x(ǁ|_).*/, "", n); c[n ": " $$2]++} \
		END {for (k in c) print "  " k, c[k]}' | sort
	@echo "survivors: cd $(MUTANTS_DIR) && $(abspath $(BIN))/mutmut results; mutmut show NAME for the diff"

clean:
	rm -rf $(VENV) build *.egg-info
