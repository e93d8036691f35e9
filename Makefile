# wmr workspace: `make run` and `make test` do all set-up on a fresh machine.
#
#   make build   create .venv, install the pinned wheels, colcon build (only what changed),
#                compile the numba kernels into numba's cache (scripts/compile_kernels.py)
#   make run     build, then run the default mission (scripts/mission.py; RUN_ARGS=... passes options)
#   make test    build, then run every test under test/ (what CI runs)
#   make test-fast  build, then run the unit tier only: every test that starts no process
#   make bench   build, then run the benchmarks under bench/
#   make lint    ruff over the whole tree (ruff.toml)
#   make clean   remove build outputs (keeps .venv)
#
# Set-up is idempotent: the venv is reinstalled only when a requirements file
# changes and colcon runs only when a file under src/ changes.

SHELL := /bin/bash
.SHELLFLAGS := -e -o pipefail -c

PYTHON ?= python3.11
VENV := $(CURDIR)/.venv
DEPS_STAMP := $(VENV)/.wmr-deps
BUILD_STAMP := install/.wmr-build
SRC_FILES := $(shell find src -type f -not -path '*/__pycache__/*' -not -name '*.pyc' 2>/dev/null)
PYTEST_ARGS ?=
RUN_ARGS ?=

# The environment every command below runs in: install/setup.bash chains the
# venv underlay (an ament prefix holding the ROS 2 wheels) and the workspace.
WMR_ENV := source install/setup.bash && export MPLBACKEND=Agg

.PHONY: build run test test-fast bench lint clean

build: $(BUILD_STAMP)

$(DEPS_STAMP): requirements.txt requirements-test.txt constraints.txt
	@echo "== bootstrap: $(VENV)"
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check \
	    -r requirements.txt -r requirements-test.txt -c constraints.txt
	@touch $@

# src/tf2_msgs stands in for tf2_msgs, which has no wheel: when the underlay (a ROS install
# sourced before make) has tf2_msgs, scripts/underlay_skips.sh makes colcon skip the stand-in so
# the installed package is used (after sourcing one, `make clean` drops an earlier stand-in).
$(BUILD_STAMP): $(DEPS_STAMP) $(SRC_FILES) scripts/venv_local_setup.sh scripts/compile_kernels.py
	@echo "== colcon build"
	@for sh in sh bash zsh; do cp scripts/venv_local_setup.sh $(VENV)/local_setup.$$sh; done
	flock .build.lock bash -c 'export COLCON_CURRENT_PREFIX=$(VENV) && \
	    source $(VENV)/local_setup.bash && unset COLCON_CURRENT_PREFIX && \
	    colcon build --symlink-install --event-handlers console_direct- \
	        $$(scripts/underlay_skips.sh tf2_msgs) \
	        --cmake-args -DPython3_EXECUTABLE=$(VENV)/bin/python -DBUILD_TESTING=OFF'
	@echo "== numba kernels"
	$(WMR_ENV) && python scripts/compile_kernels.py
	@touch $@

run: $(BUILD_STAMP)
	$(WMR_ENV) && python scripts/mission.py $(RUN_ARGS)

test: $(BUILD_STAMP)
	$(WMR_ENV) && scripts/run_pytest.sh test $(PYTEST_ARGS)

test-fast: $(BUILD_STAMP)
	$(WMR_ENV) && scripts/run_pytest.sh test -m unit $(PYTEST_ARGS)

bench: $(BUILD_STAMP)
	$(WMR_ENV) && for b in bench/*_bench.py; do echo "== $$b"; python "$$b"; done

lint: $(DEPS_STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf build install log
