# The two commands a newcomer needs:  `make run`  and  `make test`.
# Each creates ./.venv and installs the pinned requirements on first use.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
ROSENV := AMENT_PREFIX_PATH=$(abspath $(VENV)) ROS_HOME=$(abspath .ros_home) \
          ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

.PHONY: run test test-slow bench venv clean

venv: $(STAMP)

$(STAMP): requirements.txt requirements-test.txt setup.py setup.cfg package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -r requirements-test.txt
	$(BIN)/python -m pip install -q --no-deps -e .
	# the package's bytecode written once: the editable install compiles nothing, and where
	# PYTHONDONTWRITEBYTECODE is set (CI images, this workplace) every command would compile
	# its modules again (~0.2 s per plot); a source edited later is simply compiled in memory
	$(BIN)/python -m compileall -q rod_rotor_sim
	# compile the simulator kernels into the disk cache once (about a minute), so that the
	# first `make run` reaches its first sample in seconds
	$(ROSENV) $(BIN)/rod-rotor-sim warmup
	touch $(STAMP)

## The main job: the default scenario (scenarios/demo.yaml) on simulator + analyzer + recorder
## -> runs/demo-<time>/demo.mcap + a summary read back from it (runs/latest points there).
RUN_DIR := runs/demo-$(shell date -u +%Y%m%d-%H%M%S)
run: $(STAMP)
	$(ROSENV) $(BIN)/rod-rotor-sim scenario run demo --out $(RUN_DIR)
	ln -sfn $(notdir $(RUN_DIR)) runs/latest

## The whole default test suite (slow reproduction runs are opt-in: make test-slow).
test: $(STAMP)
	$(ROSENV) $(BIN)/python -m pytest -n 2 test

test-slow: $(STAMP)
	$(ROSENV) $(BIN)/python -m pytest -n 2 -m slow --run-slow test

bench: $(STAMP)
	$(ROSENV) $(BIN)/python -m benchmarks

clean:
	rm -rf $(VENV) build install log .ros_home .pytest_cache
