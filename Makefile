# Quick start: `make demo` and `make test`. Each creates or reuses the virtualenv $(VENV) with
# pinned dependencies. Where ROS 2 Jazzy is sourced (ROS_DISTRO=jazzy) its own rclpy, message
# packages and linters are used (the venv sees the system site-packages); elsewhere they come
# from the ros-jazzy-* wheels on PyPI (CPython 3.11).

VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.tecpush_ros-installed
ROS_LOCAL := ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# pytest-xdist workers for `make test` (each test file on one worker; 0: none)
TEST_WORKERS ?= 2

ifeq ($(ROS_DISTRO),jazzy)
# Jazzy's rclpy is built for the system Python (3.12 on Ubuntu 24.04).
PYTHON ?= /usr/bin/python3
VENV_FLAGS := --system-site-packages
REQS := -r requirements.txt -r requirements-test.txt
else
# The ros-jazzy-* wheels are built for CPython 3.11.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV_FLAGS :=
REQS := -r requirements.txt -r requirements-test.txt -r requirements-ros.txt
endif

.PHONY: all venv demo test test-soak bench sweep lint clean

all: test

venv: $(STAMP)

$(STAMP): requirements.txt requirements-test.txt requirements-ros.txt setup.py package.xml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python >= 3.11 needed"'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV_FLAGS) $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet $(REQS)
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

demo: venv
	$(ROS_LOCAL) $(BIN)/demo

test: venv
	$(ROS_LOCAL) $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder \
		--durations=20 test \
		--doctest-modules tecpush_ros/core tecpush_ros/sim tecpush_ros/ros tecpush_ros/bench

# The quick soak (five trials and each fault once, about 6 min; not in `make test`).
test-soak: venv
	$(ROS_LOCAL) $(BIN)/python -m pytest -q -m soak test/test_soak_quick.py

bench: venv
	mkdir -p out
	$(BIN)/bench all --json out/bench.json

# The paper's two experiments and the random family (doc/sweeps.md): about 20 min on 2 cores.
sweep: venv
	mkdir -p out
	$(BIN)/sweep fig6 --json out/sweep_fig6.json
	$(BIN)/sweep fig7 --json out/sweep_fig7.json
	$(BIN)/sweep random --json out/sweep_random.json

lint: venv
	$(BIN)/python -m pytest -q test/test_flake8.py test/test_pep257.py

clean:
	rm -rf $(VENV) build install log out .pytest_cache
