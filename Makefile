# Two commands do everything on a fresh machine with Python 3.10+: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MPLBACKEND := Agg

# The versions that made paper_figures/ (CPython 3.11 on x86_64 Linux), refreshed by `make lock`; on another
# Python or platform, or with `make install LOCK=`, pip resolves pyproject.toml's loose ranges instead.
LOCK ?= requirements/lock-py311-linux.txt
LOCK_PYTHON := 3.11
# the patch release the lock is resolved for (some pins, e.g. pymdown-extensions 14, need 3.11.5+)
LOCK_PYTHON_RESOLVE := 3.11.7
EXTRAS := baselines,solvers,distributed,docs,test,lint
comma := ,

.PHONY: install demo test docs lint format-check lock bench figures clean mutants

$(STAMP): pyproject.toml $(LOCK)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	@if [ -n "$(LOCK)" ] && $(BIN)/python -c "import sys, platform; sys.exit(not (sys.version.startswith('$(LOCK_PYTHON).') and sys.platform == 'linux' and platform.machine() == 'x86_64'))"; then \
		echo "installing the pinned versions of $(LOCK)"; \
		$(BIN)/python -m pip install --quiet -c $(LOCK) -e ".[$(EXTRAS)]"; \
	else \
		echo "no lock for this Python/platform (LOCK=$(LOCK) is for CPython $(LOCK_PYTHON), x86_64 Linux): resolving pyproject.toml's ranges"; \
		$(BIN)/python -m pip install --quiet -e ".[$(EXTRAS)]"; \
	fi
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/elmap-cvx demo --out paper_figures

test: $(STAMP)
	$(BIN)/python -m pytest

# the documentation site (docs/, mkdocs.yml) into build/site/; any warning is an error
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir build/site

# ruff check, ruff format --check and mypy (configured in pyproject.toml); all three run in CI (.ci/run)
lint: $(STAMP)
	$(BIN)/ruff check elmap_cvx tests
	$(BIN)/mypy elmap_cvx

format-check: $(STAMP)
	$(BIN)/ruff format --check elmap_cvx tests

# refresh the lock from pyproject.toml's ranges, keeping the pinned versions that still satisfy them
# (uv pip compile; `make lock UPGRADE=--upgrade` moves every package to its newest allowed version)
UPGRADE ?=
lock: $(STAMP)
	$(BIN)/python -m pip install --quiet "uv>=0.5"
	$(BIN)/uv pip compile pyproject.toml $(foreach e,$(subst $(comma), ,$(EXTRAS)),--extra $(e)) $(UPGRADE) \
		--python-version $(LOCK_PYTHON_RESOLVE) --python-platform x86_64-manylinux_2_28 --no-emit-package elmap_cvx \
		--custom-compile-command "make lock" --quiet -o $(LOCK)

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
# MUTANTS_MODULE=NAME runs one module with its own tests (section [mutants.NAME] of setup.cfg), e.g.
#   nice -n 19 make mutants MUTANTS_MODULE=constraints MUTANTS_JOBS=1 MUTANTS_DIR=/tmp/mutants-constraints
# MUTANTS_MODULE=compiled also strips the @_njit decorators of core/compiled.py in the copy
# (tests/mutants/undecorate.py; mutmut skips decorated functions) and runs with NUMBA_DISABLE_JIT=1
# (the kernels then run as Python, as they do without their decorators)
# MUTANTS_MODULE=weights (numerics/onepass's kernels) and active_set run with NUMBA_DISABLE_JIT=1 too: Numba
# cannot compile mutmut's trampolines
MUTANTS_DIR ?= /tmp/elmap_cvx-mutants
MUTANTS ?=
MUTANTS_MODULE ?=
MUTANTS_JOBS ?= 2
mutants: $(STAMP)
	$(BIN)/python -m pip install --quiet "mutmut>=3.10,<4"
	@case "$(abspath $(MUTANTS_DIR))/" in "$(CURDIR)/"*) echo "MUTANTS_DIR must lie outside this checkout"; exit 1;; esac
	rm -rf $(MUTANTS_DIR) && mkdir -p $(MUTANTS_DIR)
	git archive HEAD | tar -x -C $(MUTANTS_DIR)
	if [ -d ../shared ]; then ln -s $(abspath ../shared) $(MUTANTS_DIR)/shared; fi
	if [ -n "$(MUTANTS_MODULE)" ]; then cd $(MUTANTS_DIR) && $(abspath $(BIN))/python -c "import configparser as cp; \
		c = cp.ConfigParser(interpolation=None); c.read('setup.cfg'); s = c['mutants.$(MUTANTS_MODULE)']; \
		c['mutmut']['only_mutate'] = s['only_mutate']; c['mutmut']['pytest_add_cli_args_test_selection'] = s['tests']; \
		c.write(open('setup.cfg', 'w'))"; fi
	if [ "$(MUTANTS_MODULE)" = compiled ]; then $(BIN)/python tests/mutants/undecorate.py $(MUTANTS_DIR)/elmap_cvx/core/compiled.py; fi
	cd $(MUTANTS_DIR) && $(if $(filter compiled weights active_set,$(MUTANTS_MODULE)),NUMBA_DISABLE_JIT=1) $(abspath $(BIN))/mutmut run --max-children $(MUTANTS_JOBS) $(foreach m,$(MUTANTS),'$(m)')
	@echo "mutants per module and status (killed / survived / not checked ...):"
	@cd $(MUTANTS_DIR) && $(abspath $(BIN))/mutmut results --all true | \
		awk -F': ' '{n = $$1; sub(/^ +/, "", n); sub(/\.x(ǁ|_).*/, "", n); c[n ": " $$2]++} \
		END {for (k in c) print "  " k, c[k]}' | sort
	@echo "survivors: cd $(MUTANTS_DIR) && $(abspath $(BIN))/mutmut results; mutmut show NAME for the diff"

clean:
	rm -rf $(VENV) build *.egg-info
