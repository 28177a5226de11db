# The README's two commands are `make demo` and `make test`; both set up first.
SHELL := /bin/bash
RUN := source scripts/env.sh &&

.PHONY: setup demo test test-fast bench figures lock clean

setup:
	@bash scripts/setup.sh

demo: setup
	@./folding-cell demo

# pytest-xdist: each test module whole on one worker (its cell and fixtures are the
# module's), each worker in a ROS domain of its own, the modules in test/conftest.py's
# order. Four workers on the two cores: a fold's motion is real time, so the third
# and fourth workers' folds fill the waits (README, Development).
TEST_WORKERS ?= 4
TEST_ARGS := -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder

# The tests marked alone go after the others, on their own (test_service_load.py says why).
test: setup
	@$(RUN) python -m pytest test $(TEST_ARGS) -m "not alone" && $(RUN) python -m pytest test -m alone

test-fast: setup
	@$(RUN) python -m pytest test $(TEST_ARGS) -m "not slow and not alone" && $(RUN) python -m pytest test -m "alone and not slow"

bench: setup
	@./folding-cell bench

figures: setup
	@./folding-cell figure all

lock: setup
	@( echo "# Pinned versions of every package the set-up installed (pip freeze);"; \
	   echo "# used as constraints: pip install -r requirements.in -c requirements.lock"; \
	   .venv/bin/python -m pip freeze ) > requirements.lock

clean:
	rm -rf build install log
