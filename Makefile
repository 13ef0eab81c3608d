# paperviz: `make serve` runs the web server, `make test` the whole suite.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PIP := $(BIN)/python -m pip --disable-pip-version-check -qq

.PHONY: setup serve test demo bench clean

setup: $(STAMP)

# Reinstall only when the project description changes. pip's -qq keeps the screen for what
# matters: its errors, and ours.
$(STAMP): pyproject.toml
	@echo "Installing paperviz and what it needs into $(VENV) (the first time takes a few minutes)…"
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@$(PIP) install --upgrade pip
	@$(PIP) install -e '.[test,cluster]'
	@touch $(STAMP)
	@echo "Installed."

serve: setup
	$(BIN)/paperviz serve

test: setup
	$(BIN)/python -m pytest -q

demo: setup
	$(BIN)/paperviz demo

bench: setup
	@for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
