# Set-up and the two commands the README promises. `make demo` and `make test` create
# .venv on first use; torch is installed first, pinned to the CPU build on this machine's
# disk, so no dependency pulls a multi-GB CUDA build.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-ros2 lint bench clean-venv

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet "torch==2.13.0"
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/pulslam demo

test: $(STAMP)
	$(BIN)/ruff check pulslam tests benchmarks
	$(BIN)/python -m pytest -q

# The ROS 2 nodes as processes over real DDS (needs the ros2 extra, else they skip); kept out
# of `make test` so that no other test loads the machine while they time their topics.
test-ros2: $(STAMP)
	$(BIN)/python -m pytest -q -m ros2_dds tests/ros2

lint: $(STAMP)
	$(BIN)/ruff check pulslam tests benchmarks

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean-venv:
	rm -rf $(VENV)
