# Two commands do all set-up on a fresh machine (see README):
#   make run    – installs into .venv, then runs the main job on the default configuration
#   make test   – installs into .venv, then lints (ruff) and runs the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: run test lint bench reproduce clean clean-numba

$(STAMP): requirements.txt requirements-test.txt setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -r requirements-test.txt
	$(BIN)/pip install --quiet --no-deps -e .
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/hysteresis-control bringup --config config/example_7_1.yaml --duration 20

lint: $(STAMP)
	$(BIN)/ruff check .

test: lint
	ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-$$(( $$$$ % 100 + 100 ))} $(BIN)/python -m pytest -q test

bench: $(STAMP)
	$(BIN)/hysteresis-control bench --duration 60
	$(BIN)/python benchmarks/bench_bag.py --seconds 10

reproduce: $(STAMP)
	$(BIN)/hysteresis-control reproduce

clean: clean-numba
	rm -rf $(VENV) build install log *.egg-info

# numba's on-disk kernel cache: stale after an edit of a kernel another module's kernel calls
clean-numba:
	find hysteresis_control -name '*.nbi' -delete -o -name '*.nbc' -delete
