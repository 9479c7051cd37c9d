# Two commands do all set-up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow venv lint bench clean fmu native check-win64

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# the compiled stepping kernel is built by the install: its sources are prerequisites too
KERNEL_SOURCES := $(wildcard fmu_src/airfoil_rom/kernel/*.c fmu_src/airfoil_rom/kernel/*.h)

$(STAMP): $(BIN)/python pyproject.toml setup.py $(KERNEL_SOURCES)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python build_fmu.py
	$(BIN)/airfoil-rom flutter
	$(BIN)/airfoil-rom lift --motion pitch --k 1.0
	$(BIN)/airfoil-rom simulate --speed-ratio 0.3 --tau-end 1000
	$(BIN)/python -m scenarios.run_all --out out
	@echo "demo done: the report is out/report.md (figures and data beside it; the FMU's messages in out/fmu.log)"

fmu: $(STAMP)
	$(BIN)/python build_fmu.py

# the native FMU (the model in C: linux64, and win64 where mingw-w64 is installed)
native: $(STAMP)
	$(BIN)/python build_fmu.py --native

# the native FMU's win64 binary under wine, loaded by the project's C host cross-compiled with
# mingw-w64; installs gcc-mingw-w64-x86-64 and wine64 (Debian) if they are missing
SUDO ?= $(shell [ "$$(id -u)" = 0 ] || echo sudo)
check-win64: $(STAMP)
	@if ! command -v x86_64-w64-mingw32-gcc >/dev/null || [ ! -x /usr/lib/wine/wine64 ]; then \
	  $(SUDO) apt-get update -qq && \
	  $(SUDO) apt-get install -y -qq --no-install-recommends gcc-mingw-w64-x86-64 wine64; fi
	NATIVE_REQUIRE_WIN64=1 $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_native_c_host.py -k win64

# the default run (under 5 minutes on 2 cores); the endurance runs (marked slow) are test-slow.
# Tests run on one worker process per core (pytest-xdist), at most 4: each worker builds the FMUs
# it uses once, so more workers would spend more on builds than they save; a file's tests stay on
# one worker (--dist loadfile), so that its module fixtures are computed once.
TEST_WORKERS ?= $(shell $(PYTHON) -c "import os; print(min(4, os.cpu_count() or 1))")
test: $(STAMP)
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

test-slow: $(STAMP)
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile -m slow

lint: $(STAMP)
	$(BIN)/ruff check fmu_src tests benchmarks scenarios tools build_fmu.py build_native.py build_facts.py setup.py

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf $(VENV) build dist *.egg-info fmu_src/*.egg-info
