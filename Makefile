# denoc-bench: `make report` runs the main job, `make test` the test suite.
# Both build a local virtual environment (.venv) from pyproject.toml first, after the system
# packages the tests need (Debian's chromium for the real-browser test of the report, Mesa's
# EGL and OSMesa for the offscreen render of an exported MJCF file).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out

.PHONY: setup system-deps report test lint bench clean

# Debian packages the tests use; installed with apt-get when missing (as root, or via sudo).
# libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri: MUJOCO_GL=egl (Mesa's software renderer
# where there is no GPU); libosmesa6: MUJOCO_GL=osmesa, the fallback (tests/test_export_visuals.py)
SYSTEM_PACKAGES := chromium libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri libosmesa6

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
