# Two commands on a fresh machine: `make demo` and `make test`. Both build .venv when it is missing or
# pyproject.toml changed.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_ARGS ?=
# Most integration tests wait on sockets and simulated flight, not on the CPU: three workers on two cores
# halve the wall time (`make test PYTEST_WORKERS=0` runs everything in one process).
PYTEST_WORKERS ?= 3

.PHONY: demo test bench lint typecheck clean browser tak-server test-tak-server bench-tak-server assets mutate crash-loop \
        test-under-load
# The browser pages' npm packages (package.json, pinned by package-lock.json), copied into the Python package's
# static files: the installed package serves them itself, nothing is fetched from the network at run time.
ASSETS := api/static/vendor/.built

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (MARS needs Python >= 3.11); run 'make PYTHON=python3.X ...'" >&2; exit 1; }
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	# MAVProxy's declared dependencies pull in a GUI stack of >1 GB; its console works without them.
	$(BIN)/python -m pip install --quiet --no-deps mavproxy
	@touch $(STAMP)

# The viewer tests drive /usr/bin/chromium; a missing browser is an error, not a skip (tests/skip_policy.py).
browser:
	@test -x /usr/bin/chromium || { command -v apt-get >/dev/null 2>&1 || \
	  { echo "error: /usr/bin/chromium is missing and apt-get is not available to install it; install Chromium (the viewer tests need it)" >&2; exit 1; }; \
	  apt-get install -y --no-install-recommends chromium >/dev/null 2>&1 || \
	  (apt-get update >/dev/null 2>&1 && apt-get install -y --no-install-recommends chromium >/dev/null 2>&1) || \
	  { echo "error: could not install chromium with apt-get (offline, or not root?); the viewer tests need /usr/bin/chromium" >&2; exit 1; }; }

$(ASSETS): package.json package-lock.json tools/assets.py
	$(PYTHON) tools/assets.py

assets: $(ASSETS)

demo: $(STAMP) $(ASSETS)
	$(BIN)/mars demo

test: $(STAMP) browser $(ASSETS)
	@$(BIN)/python -m pytest -n $(PYTEST_WORKERS) $(TEST_ARGS); rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests" >&2; exit 1; fi; exit $$rc

# The whole suite as CI runs it (CI=true, three workers) beside two busy processes, which end with it: the flakiness
# check of docs/hardening.md ("The suite under load"). LOAD_TEST_ARGS narrows it, e.g. to one file.
LOAD_TEST_ARGS ?= -p no:cacheprovider -q -rfE --durations=10
test-under-load: $(STAMP) browser $(ASSETS)
	@timeout 3600 yes > /dev/null & y1=$$!; timeout 3600 yes > /dev/null & y2=$$!; \
	  echo "two busy processes ($$y1, $$y2) beside the suite; load average $$(cut -d' ' -f1-3 /proc/loadavg)"; \
	  CI=true $(MAKE) --no-print-directory test PYTEST_WORKERS=3 TEST_ARGS="$(LOAD_TEST_ARGS)"; rc=$$?; \
	  kill $$y1 $$y2 2>/dev/null; echo "load average at the end $$(cut -d' ' -f1-3 /proc/loadavg)"; exit $$rc

# The kill -9 crash test over 20 seeds (seeds 12-31; 12 minutes on two workers on a loaded machine): nothing
# acknowledged may be lost in any of them.
crash-loop: $(STAMP)
	MARS_CRASH_RUNS=20 $(BIN)/python -m pytest -n $(PYTEST_WORKERS) -p no:cacheprovider tests/hardening/test_crash.py

bench: $(STAMP) $(ASSETS)
	$(BIN)/mars bench all --report docs/benchmarks.md

# Mutation testing of the pure core (mutmut; what is mutated and which fast unit tests run: pyproject.toml
# [tool.mutmut]), then the score per module and every surviving mutant (tests/mutation_score.py). Over 7,500
# mutants in all, hours on two shared cores: scope it, e.g. `make mutate MUTATE='api.hub* mavlink_io.command*'`.
# Results stay in mutants/; a re-run skips what was already tried (delete mutants/ after changing tests).
MUTATE ?=
MUTATE_JOBS ?= 1
mutate: $(STAMP)
	nice -n 10 $(BIN)/mutmut run --max-children $(MUTATE_JOBS) $(MUTATE)
	@$(BIN)/python -m tests.mutation_score $(patsubst %*,%,$(MUTATE))

lint: $(STAMP)
	$(BIN)/ruff check mission planner mavlink_io api sim_vehicle mars bench tests

typecheck: $(STAMP)
	$(BIN)/mypy

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis node_modules api/static/vendor mutants

# The real TAK server test (docs/tak.md): OpenTAKServer 1.7.13 in its own venv (about 540 MB) with Debian's
# RabbitMQ and PostgreSQL + PostGIS. Not part of `make test` (the install alone takes minutes); needs root.
TAK_SERVER := .tak-server
$(TAK_SERVER)/.installed:
	@command -v rabbitmq-server >/dev/null 2>&1 && test -x /usr/lib/postgresql/15/bin/initdb && \
	  dpkg -s postgresql-15-postgis-3 >/dev/null 2>&1 || \
	  (apt-get update >/dev/null && apt-get install -y --no-install-recommends rabbitmq-server postgresql-15-postgis-3)
	@test -x $(TAK_SERVER)/venv/bin/python || $(PYTHON) -m venv $(TAK_SERVER)/venv
	$(TAK_SERVER)/venv/bin/python -m pip install --quiet 'opentakserver==1.7.13'
	@touch $@

tak-server: $(TAK_SERVER)/.installed

test-tak-server: $(STAMP) $(TAK_SERVER)/.installed
	MARS_OTS_VENV=$(abspath $(TAK_SERVER))/venv $(BIN)/python -m pytest -n 0 tests/tak/test_real_server.py

bench-tak-server: $(STAMP) $(TAK_SERVER)/.installed
	MARS_OTS_VENV=$(abspath $(TAK_SERVER))/venv $(BIN)/python -m tests.tak.ots
