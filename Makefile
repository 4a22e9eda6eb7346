# denoc-bench: `make report` runs the main job, `make test` the test suite.
# Both build a local virtual environment (.venv) from pyproject.toml first, after the system
# packages the tests need (Debian's chromium for the real-browser test of the report, Mesa's
# EGL and OSMesa for the offscreen render of an exported MJCF file).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out

.PHONY: setup system-deps report test test-fast lint bench clean upgrade

# Debian packages the tests use; installed with apt-get when missing (as root, or via sudo).
# libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri: MUJOCO_GL=egl (Mesa's software renderer
# where there is no GPU); libosmesa6: MUJOCO_GL=osmesa, the fallback (tests/test_backends/test_export_visuals.py)
SYSTEM_PACKAGES := chromium libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri libosmesa6

system-deps:
	@bash scripts/system-deps.sh $(SYSTEM_PACKAGES)

# Every install goes through constraints.txt: the versions the tolerance profile, the docs and
# the tests were measured with (`make upgrade` moves them).
$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q -c constraints.txt --upgrade pip
	$(BIN)/pip install -q -c constraints.txt -e '.[dev]'
	touch $@

setup: $(VENV)/.installed

# --gate: the exit code is the agreement gate's (docs/reports.md), so `make report` fails when a
# backend disagrees with denoc beyond the tolerance profile (README.md, "Quick start")
report: setup
	$(BIN)/denoc-bench matrix --out $(OUT) --jobs 2 --gate

# pytest exits 5 when it collects no test: that is a failure here, as any non-zero exit.
# One xdist worker per core, --dist loadfile keeping a module's tests (and so its module-scoped
# fixtures: a matrix, the browser, the bad-input corpus) in one worker; then, alone, the tests
# marked `timing` (the report's render-time bounds, which fail with another worker beside
# them).  Measured in README.md, "Tests".
test: system-deps setup
	$(BIN)/pytest -q -n auto --dist loadfile -m "not timing"
	$(BIN)/pytest -q -m timing

# The fast tier: every test not marked slow (pyproject.toml's markers); every package's test
# folder keeps tests in it (tests/conftest.py refuses a tier that leaves one empty).
test-fast: system-deps setup
	$(BIN)/pytest -q -n auto --dist loadfile -m "not slow"

# ruff, then the import contracts of .importlinter: denoc <- backends <- scenarios <- reports
# and no import cycle inside any package
lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

# the per-call timings and the scaling study; add --compile-time for numba's cold compile
bench: setup
	$(BIN)/denoc-bench bench --json $(OUT)/bench.json

# Move every pin to the newest release: resolve the project's dependencies afresh in a scratch
# environment, write its versions to constraints.txt, rebuild .venv from them, run the whole
# suite, then run the default matrix and re-measure the tolerance profile against it
# (scripts/measure_profile.py: every bound against its measured deviation and the profile's
# 1.5x rule; exit 1 names the entries to re-measure).  Review the diff of constraints.txt and
# of the profile before committing.
UPGRADE_VENV := .venv-upgrade
upgrade: system-deps
	rm -rf $(UPGRADE_VENV)
	$(PYTHON) -m venv $(UPGRADE_VENV)
	$(UPGRADE_VENV)/bin/pip install -q --upgrade pip
	$(UPGRADE_VENV)/bin/pip install -q -e '.[dev]'
	{ sed -n '/^#/p' constraints.txt; \
	  $(UPGRADE_VENV)/bin/pip --version | awk '{print "pip==" $$2}'; \
	  $(UPGRADE_VENV)/bin/pip freeze --exclude-editable | grep -v '^denoc-bench'; } > constraints.txt.new
	mv constraints.txt.new constraints.txt
	rm -rf $(UPGRADE_VENV) $(VENV)
	$(MAKE) test
	$(BIN)/denoc-bench matrix --out $(OUT)/upgrade --jobs 2
	$(BIN)/python scripts/measure_profile.py $(OUT)/upgrade

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
