# evoimrl: set-up and main jobs. Every target creates .venv and installs the package first.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

EXAMPLES := $(VENV)/.examples

.PHONY: install run test test-examples lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	# compile the lifetime kernels into numba's cache now, not at the first command
	$(BIN)/python -m evoimrl.lifetime.warm
	touch $(STAMP)

install: $(STAMP)  ## set-up only: .venv with the package and its test tools

RUN_DIR := runs/paper
RUN_PRESET := paper

run: $(STAMP)  ## the paper's experiment (paper preset), then its figures and report; resumes if interrupted
	@if [ -f $(RUN_DIR)/checkpoint.json ]; then \
		$(BIN)/evoimrl evolve --resume $(RUN_DIR); \
	else \
		$(BIN)/evoimrl evolve --preset $(RUN_PRESET) --out $(RUN_DIR); \
	fi
	$(BIN)/evoimrl report $(RUN_DIR) --format png,svg --quiet
	@echo "figures: $(RUN_DIR)/figures/  (PNG and SVG)"
	@echo "report:  $(RUN_DIR)/report.html  (open in a browser)"
	@echo "next:    $(BIN)/evoimrl lifetime $(RUN_DIR)   # replay the best individual"
	@echo "         $(BIN)/evoimrl diagnose $(RUN_DIR)   # its experts' skills and learning curves"
	@echo "         $(BIN)/evoimrl animate $(RUN_DIR) --phase T0 --out robot.gif"

TEST_JOBS ?= auto

test: $(STAMP)  ## the test suite, one process per core (TEST_JOBS=0: in this process)
	$(BIN)/python -m pytest -n $(TEST_JOBS) --dist loadfile

$(EXAMPLES): $(STAMP)
	# torch pinned to the CPU build this machine class carries on disk
	$(BIN)/python -m pip install --quiet "torch==2.13.0" "stable-baselines3>=2.3"
	touch $(EXAMPLES)

test-examples: $(EXAMPLES)  ## the Stable-Baselines3 example on the Gymnasium environment
	$(BIN)/python -m pytest tests/test_example.py

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)  ## ns per step of the lifetime kernel
	$(BIN)/evoimrl bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
	find src -name __pycache__ -type d -exec rm -rf {} +
