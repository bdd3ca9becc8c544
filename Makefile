# kcurve: the two commands are `make run` (set up .venv and start the service) and
# `make test` (set up .venv and run every check). Both work on a fresh machine with python3.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip

.PHONY: run test lint unit e2e bench openapi container-check deploy-check clean

$(PY):
	@echo ">> creating $(VENV) with $$($(PYTHON) --version)"
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade "pip==25.3"

$(VENV)/.runtime: requirements.lock | $(PY)
	@echo ">> installing runtime dependencies (hash-locked)"
	$(PIP) install --quiet --require-hashes -r requirements.lock
	@touch $@

$(VENV)/.dev: requirements.lock requirements-dev.lock $(VENV)/.runtime
	@echo ">> installing test dependencies (hash-locked)"
	$(PIP) install --quiet --require-hashes -r requirements.lock -r requirements-dev.lock
	@touch $@

run: $(VENV)/.runtime
	@echo ">> starting kcurve on $${KCURVE_HOST:-0.0.0.0}:$${KCURVE_PORT:-8080}"
	exec $(PY) -m service

lint: $(VENV)/.dev
	@echo ">> ruff"
	$(VENV)/bin/ruff check solver service tests bench scripts
	@echo ">> mypy (strict)"
	$(VENV)/bin/mypy

unit: $(VENV)/.dev
	@echo ">> pytest (solver, service against a live server, contract, schemathesis)"
	$(PY) -m pytest -m "not e2e"

# The playground in headless Chromium: Debian's chromium (installed with apt when missing and
# root; else set KCURVE_CHROMIUM), driven by Playwright with executable_path (no download).
e2e: $(VENV)/.dev
	@if [ -z "$$KCURVE_CHROMIUM" ] && ! command -v chromium >/dev/null; then \
	  if [ "$$(id -u)" = 0 ]; then echo ">> installing Debian chromium"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium >/dev/null; \
	  else echo "chromium not found: apt-get install chromium, or set KCURVE_CHROMIUM"; exit 1; fi; fi
	@echo ">> pytest -m e2e (playground in headless $$($${KCURVE_CHROMIUM:-chromium} --version 2>/dev/null))"
	$(PY) -m pytest -m e2e

test: lint unit e2e

bench: $(VENV)/.dev
	$(PY) bench/solver.py
	$(PY) bench/vectorize.py
	$(PY) bench/hermite.py
	$(PY) bench/playground.py

openapi: $(VENV)/.dev
	$(PY) scripts/export_openapi.py
	@git --no-pager diff --stat -- api/openapi.yaml || true

container-check:
	bash scripts/container-check.sh

deploy-check: $(VENV)/.dev
	bash scripts/validate-deploy.sh

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
