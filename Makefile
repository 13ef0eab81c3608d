# paperviz: `make serve` runs the web server, `make test` the whole suite, `make test-fast` its fast tier.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
# What serving needs (`pip install -e .`), and on top of it what the tests and the cluster need
# (the test and cluster extras: pytest, Playwright, schemathesis, Ray…): a student who only
# serves never downloads the second. Each stamp reinstalls only when pyproject.toml changes.
STAMP_SERVE := $(VENV)/.installed-serve
STAMP_TEST := $(VENV)/.installed-test
PIP := $(BIN)/python -m pip --disable-pip-version-check -qq
PYTEST := $(BIN)/python -m pytest -q
# The tiers are markers tests/conftest.py applies (pyproject.toml lists them). The fast tier is
# what is in none; the serial ones run one test at a time (their servers, browsers and Ray need
# the cores and keep their timing); everything else on 2 workers (pytest-xdist; a file's tests
# stay together, in order, on one worker, with its module-scoped app).
SLOW := browser or server or ray or sweep or bigfile
SERIAL := browser or server or ray
XDIST := -n 2 --dist loadfile

.PHONY: setup setup-test serve test test-fast lint demo bench clean

setup: $(STAMP_SERVE)

setup-test: $(STAMP_TEST)

# pip's -qq keeps the screen for what matters: its errors, and ours.
$(STAMP_SERVE): pyproject.toml
	@echo "Installing paperviz and what serving needs into $(VENV) (the first time takes a few minutes)…"
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@$(PIP) install --upgrade pip
	@$(PIP) install -e .
	@touch $@
	@echo "Installed."

$(STAMP_TEST): $(STAMP_SERVE) pyproject.toml
	@echo "Installing what the tests and the cluster need (pytest, Playwright, schemathesis, Ray)…"
	@$(PIP) install -e '.[test,cluster]'
	@touch $@
	@echo "Installed."

serve: $(STAMP_SERVE)
	$(BIN)/paperviz serve

# The layers of pyproject.toml's [tool.importlinter].
lint: $(STAMP_TEST)
	$(BIN)/lint-imports --no-cache

# The whole suite: the layers, what may share the cores on 2 workers, then the serial tiers.
# Every step runs; any failing fails it (and pytest fails on a step that collected no test).
test: $(STAMP_TEST)
	@status=0; \
	$(BIN)/lint-imports --no-cache || status=1; \
	echo "== on 2 workers: not ($(SERIAL))"; \
	$(PYTEST) $(XDIST) -m "not ($(SERIAL))" || status=1; \
	echo "== one at a time: $(SERIAL)"; \
	$(PYTEST) -m "$(SERIAL)" || status=1; \
	exit $$status

test-fast: $(STAMP_TEST)
	$(PYTEST) $(XDIST) -m "not ($(SLOW))"

demo: $(STAMP_SERVE)
	$(BIN)/paperviz demo

bench: $(STAMP_TEST)
	@for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
