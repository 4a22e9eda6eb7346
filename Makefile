# denoc-bench: `make report` runs the main job, `make test` the test suite.
# Both build a local virtual environment (.venv) from pyproject.toml first, after the system
# packages the tests need (Debian's chromium for the real-browser test of the report).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out

.PHONY: setup system-deps report test lint bench clean

# Debian packages the tests use; installed with apt-get when missing (as root, or via sudo).
SYSTEM_PACKAGES := chromium

system-deps:
	@bash scripts/system-deps.sh $(SYSTEM_PACKAGES)

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $@

setup: $(VENV)/.installed

report: setup
	$(BIN)/denoc-bench matrix --out $(OUT) --jobs 2

# pytest exits 5 when it collects no test: that is a failure here, as any non-zero exit.
test: system-deps setup
	$(BIN)/pytest -q

# ruff, then the import contracts of .importlinter: denoc <- backends <- scenarios <- reports
# and no import cycle inside any package
lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

bench: setup
	$(BIN)/denoc-bench bench --json $(OUT)/bench.json

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
