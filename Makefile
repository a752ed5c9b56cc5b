# flexjoint: the two commands are `make demo` and `make test`; each sets up what it needs first.
SHELL := /bin/bash
ROOT := $(abspath .)
PYTEST_ARGS ?=
LIVE_ARGS ?=
ENV := source $(ROOT)/scripts/env.sh

.PHONY: setup test demo live report bench lint soak clean

setup:
	@bash scripts/setup.sh

test: setup
	@$(ENV) && cd $(ROOT) && python -m pytest $(PYTEST_ARGS)

lint: setup
	@$(ENV) && ruff check .

demo: setup
	@bash scripts/run_demo.sh

soak:
	@bash scripts/soak.sh

# the ideal scenario at real-time pace with the Foxglove live view; LIVE_ARGS="--pace 0.1 --port 8766"
live: setup
	@$(ENV) && cd $(ROOT) && python -m flexjoint_live.run_live $(LIVE_ARGS)

bench: setup
	@$(ENV) && python -m flexjoint_bench.bench

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log ros2_ws/.build-stamp results
