SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c

.PHONY: setup trial sweep reproduce test test-fast lint bench bench-latency clean

setup:
	bash scripts/setup.sh

trial: setup
	. scripts/env.sh && walker trial --robot sim --speed 0.3 --duration 20 --composed

sweep: setup
	. scripts/env.sh && walker sweep --out out/sweep

reproduce: setup
	. scripts/env.sh && mkdir -p out/reproduce && walker reproduce energy --plots out/reproduce && walker reproduce tracking --plots out/reproduce
	@echo "Plots written to $(CURDIR)/out/reproduce/"

# the tests that start no process on two workers (a test file each), then the slow ones (graphs, trials,
# recorders) one at a time: they keep both cores busy themselves, and two at once starve each other's
# niced observers
test: setup
	. scripts/env.sh && rc=0 && { python -m pytest -q -m "not slow" -n 2 --dist loadfile || rc=$$?; } \
		&& { python -m pytest -q -m slow || rc=$$?; } && exit $$rc

# the tests that start no process (no node, graph, trial or recorder process; see the `slow` marker)
test-fast: setup
	. scripts/env.sh && python -m pytest -q -m "not slow" -n 2 --dist loadfile

lint: setup
	. scripts/env.sh && ruff check .

bench: setup
	. scripts/env.sh && python bench/bench_tracking_sweep.py

bench-latency: setup
	. scripts/env.sh && python bench/bench_graph_latency.py --duration 60

clean:
	rm -rf out build *.egg-info .pytest_cache .ruff_cache .hypothesis
	find . -path ./.venv -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +
