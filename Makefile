# lanefree: top-level entry points.
#
#   make deps        install missing Debian packages (scripts/install-deps.sh) and the
#                    browser test's npm packages (scripts/install-npm-deps.sh)
#   make build       Release build in build/ (warnings are errors)
#   make build-asan  Debug + AddressSanitizer/UBSan build in build-asan/ (no benchmarks)
#   make build-tsan  RelWithDebInfo + ThreadSanitizer build in build-tsan/ (tests only)
#   make test-tsan   the threaded tests ($(TSAN_TESTS)) under ThreadSanitizer (part of make test)
#   make test        deps, both builds, ctest on both (ASan skips tests labelled slow),
#                    then the Python tests (figure scripts; the lanefree module and sweeps,
#                    on build/python) and the browser test of replay.html
#   make run         simulate $(SCENARIO) (default: the rush hour, scenarios/etoile-rush.toml)
#                    into $(OUT), draw its macroscopic figures, print the headline numbers
#                      make run SCENARIO=scenarios/foo.toml [OUT=runs/foo] [FIGURES=micro|macro|both]
#                               [FIGURES_ARGS=--corridors] (FIGURES_ARGS go to scripts/figures.py)
#   make verify      the acceptance runs: etoile-rush seeds $(VERIFY_SEEDS) (rotating priority)
#                    and one entering-priority run into $(VERIFY_DIR), their figures, and the
#                    table of scripts/verify.py (exit 1 when a target is missed)
#   make verify-geometries
#                    generated roundabouts under demand (scripts/verify_geometries.py, not part
#                    of `make test`): for each generator seed $(GEOMETRIES_SEEDS) (default the
#                    fixed 101-120) a capacity probe, then 0.5x and 1.5x the measured capacity
#                    for 1200 s each, into $(GEOMETRIES_DIR); prints the table, writes
#                    results.csv and capacity.png (exit 1 when a target is missed)
#                      make verify-geometries [GEOMETRIES_SEEDS='101 102'] [GEOMETRIES_ARGS='--duration 120']
#   make verify-lone every OD of 30 generated roundabouts, a lone vehicle at a time from three
#                    lateral positions, held to the whole bar (the same test make test runs,
#                    on its own)
#   make verify-corners
#                    lone trips on 17 rings built at the envelope's corners (scripts/verify_corners.py,
#                    not part of `make test`), every OD from three lateral positions at v* and
#                    released at 2 m/s, held to the whole bar, into $(CORNERS_DIR) (exit 1 when a trip fails)
#                      make verify-corners [CORNERS_ARGS='--rings A P --speeds v*']
#   make ablation    the paper profile, the default and the default minus each extension
#                    (scripts/ablation.py, not part of `make test`) on etoile-rush seeds
#                    $(ABLATION_SEEDS), etoile-dense and two generated roundabouts, into
#                    $(ABLATION_DIR)/ablation.md and ablation.csv (resumes where it stopped)
#                      make ablation [ABLATION_SEEDS='1 2'] [ABLATION_ARGS='--generated 108:28.5']
#   make study       the demand study (sweeps/etoile-study.toml, not part of `make test`): the
#                    Etoile rush hour at 0.25x-1.5x demand, both policies, 5 seeds, on a local
#                    Dask cluster of $(STUDY_WORKERS) workers (default one per core) into
#                    runs/study/, then its fundamental diagram runs/study/study-fd.png
#                    and the diagram's points runs/study/study-levels.csv
#                      make study [STUDY_WORKERS=2] [STUDY_SWEEP=sweeps/other.toml]
#   make compare     overlay the figures of $(OUT) and $(COMPARE) (default: the two rush runs)
#   make bench       run the benchmarks of the Release build: the rush hour and generated
#                    roundabouts at 1 and 2 threads (real-time factor, vehicle updates/s,
#                    pair evaluations/s; docs/benchmarks.md), then the kernels
#   make format      clang-format -i the C++ sources in src tests bench
#   make clean       remove build/ and build-asan/ (runs/ is kept)

SHELL := /bin/bash

PYTHON     ?= /usr/bin/python3
JOBS       ?= $(shell nproc 2>/dev/null || echo 2)
CTEST_JOBS ?= 2

BUILD_DIR ?= build
ASAN_DIR  ?= build-asan
TSAN_DIR  ?= build-tsan
# the tests of the threaded code, run under ThreadSanitizer by test-tsan
TSAN_TESTS ?= WorkerPool.*:Threads.*:TrajectoryWriter.*

SCENARIO     ?= scenarios/etoile-rush.toml
OUT          ?= runs/$(basename $(notdir $(SCENARIO)))
FIGURES      ?= macro
FIGURES_ARGS ?=
BENCH_ARGS   ?=
RUN_ARGS     ?=

# acceptance runs (make verify); VERIFY_SET adds --set overrides to every run, e.g. a
# shortened demand for a smoke test: VERIFY_SET='demand.generate.total=40 ...'
VERIFY_DIR     ?= runs/verify
VERIFY_SEEDS   ?= 1 2 3 4 5
VERIFY_SET     ?=
VERIFY_ARGS    ?=
# generated roundabouts under demand (make verify-geometries); an empty
# GEOMETRIES_SEEDS means the script's fixed default, seeds 101-120
GEOMETRIES_DIR   ?= runs/verify-geometries
GEOMETRIES_SEEDS ?=
GEOMETRIES_ARGS  ?=
# lone trips at the envelope's corners (make verify-corners)
CORNERS_DIR    ?= runs/verify-corners
CORNERS_ARGS   ?=
# the ablation table (make ablation)
ABLATION_DIR   ?= runs/ablation
ABLATION_SEEDS ?= 1 2 3 4 5
ABLATION_ARGS  ?=
# the demand study (make study); an empty STUDY_WORKERS means one worker per core
STUDY_SWEEP   ?= sweeps/etoile-study.toml
STUDY_DIR     ?= runs/study
STUDY_WORKERS ?=
# the Python module as the build leaves it (docs/python.md)
PYTHONPATH_BUILD := $(BUILD_DIR)/python
COMPARE        ?= runs/etoile-rush-entering
COMPARE_OUT    ?= runs/compare

FORMAT_DIRS := src tests bench

.PHONY: all deps build build-asan build-tsan test test-cpp test-asan test-tsan test-python test-browser run \
        verify verify-geometries verify-lone verify-corners ablation study compare bench format format-check clean

# Targets run one after another; ninja and ctest do the parallel work.
.NOTPARALLEL:

all: build

deps:
	@bash scripts/install-deps.sh
	@bash scripts/install-npm-deps.sh

build: deps
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release -DLANEFREE_WERROR=ON
	ninja -C $(BUILD_DIR) -j $(JOBS)

build-asan: deps
	cmake -S . -B $(ASAN_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Debug -DLANEFREE_SANITIZE=ON \
	      -DLANEFREE_BENCH=OFF -DLANEFREE_WERROR=ON
	ninja -C $(ASAN_DIR) -j $(JOBS)

build-tsan: deps
	cmake -S . -B $(TSAN_DIR) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLANEFREE_TSAN=ON \
	      -DLANEFREE_BENCH=OFF -DLANEFREE_WERROR=ON
	ninja -C $(TSAN_DIR) -j $(JOBS) lanefree_tests

test: deps build build-asan build-tsan
	ctest --test-dir $(BUILD_DIR) --output-on-failure --no-tests=error -j$(CTEST_JOBS) -LE browser
	ctest --test-dir $(ASAN_DIR) --output-on-failure --no-tests=error -j$(CTEST_JOBS) -LE slow
	@$(MAKE) --no-print-directory test-tsan
	$(PYTHON) -m unittest discover -s tests/figures
	PYTHONPATH=$(PYTHONPATH_BUILD) $(PYTHON) -m unittest discover -s tests/python
	@$(MAKE) --no-print-directory test-browser

# The pieces of `test`, each on its own (they do not rebuild).
test-cpp:
	ctest --test-dir $(BUILD_DIR) --output-on-failure --no-tests=error -j$(CTEST_JOBS)

test-asan:
	ctest --test-dir $(ASAN_DIR) --output-on-failure --no-tests=error -j$(CTEST_JOBS) -LE slow

# halt_on_error: any data race fails the run (exit code 66); the TSan build's
# lanefree_tests holds the threaded tests only (tests/parallel_test.cpp)
test-tsan:
	TSAN_OPTIONS="halt_on_error=1 exitcode=66" ./$(TSAN_DIR)/lanefree_tests --gtest_filter='$(TSAN_TESTS)'

test-python:
	$(PYTHON) -m unittest discover -s tests/figures
	PYTHONPATH=$(PYTHONPATH_BUILD) $(PYTHON) -m unittest discover -s tests/python

# replay.html in Debian's chromium (tests/browser/replay.test.mjs, the ctest labelled browser)
test-browser:
	ctest --test-dir $(BUILD_DIR) --output-on-failure --no-tests=error -L browser

run: deps build
	./$(BUILD_DIR)/lanefree run $(SCENARIO) --out $(OUT) $(RUN_ARGS)
	@if [ "$(FIGURES)" = macro ] || [ "$(FIGURES)" = both ]; then \
	  $(PYTHON) scripts/macro_figures.py $(OUT); fi
	@if [ "$(FIGURES)" = micro ] || [ "$(FIGURES)" = both ]; then \
	  $(PYTHON) scripts/figures.py $(OUT) $(FIGURES_ARGS); fi
	@echo
	@$(PYTHON) scripts/verify.py --report $(OUT)
	@echo
	@echo "Run of $(SCENARIO) written to $(OUT)/:"
	@ls -1 $(OUT) | sed 's|^|  $(OUT)/|'
	@if [ "$(FIGURES)" != micro ]; then \
	  echo "Figures: $(OUT)/fd.png $(OUT)/timeseries.png $(OUT)/snapshot.png"; fi
	@if [ "$(FIGURES)" != macro ]; then \
	  echo "Figures: $(OUT)/paths.png $(OUT)/speed.png $(OUT)/acceleration.png $(OUT)/steering.png"; fi
	@echo "Replay: $(OUT)/replay.html"

# seed 1 of each policy keeps its trajectories (for the snapshots); the others do not
verify: deps build
	@set -e; mkdir -p $(VERIFY_DIR); \
	sets=""; for s in $(VERIFY_SET); do sets="$$sets --set $$s"; done; \
	for seed in $(VERIFY_SEEDS); do \
	  traj=""; [ "$$seed" = "$(firstword $(VERIFY_SEEDS))" ] || traj=--no-trajectories; \
	  echo "verify: etoile-rush seed $$seed"; \
	  ./$(BUILD_DIR)/lanefree run scenarios/etoile-rush.toml --out $(VERIFY_DIR)/etoile-rush-s$$seed \
	      --seed $$seed --quiet $$traj $$sets; \
	done; \
	echo "verify: etoile-rush-entering seed $(firstword $(VERIFY_SEEDS))"; \
	./$(BUILD_DIR)/lanefree run scenarios/etoile-rush-entering.toml --quiet \
	    --out $(VERIFY_DIR)/etoile-rush-entering-s$(firstword $(VERIFY_SEEDS)) \
	    --seed $(firstword $(VERIFY_SEEDS)) $$sets
	$(PYTHON) scripts/macro_figures.py $(VERIFY_DIR)/etoile-rush-s$(firstword $(VERIFY_SEEDS)) \
	    $(VERIFY_DIR)/etoile-rush-entering-s$(firstword $(VERIFY_SEEDS)) --out $(VERIFY_DIR)/figures
	@echo
	$(PYTHON) scripts/verify.py $(foreach s,$(VERIFY_SEEDS),$(VERIFY_DIR)/etoile-rush-s$(s)) \
	    --safety-only $(VERIFY_DIR)/etoile-rush-entering-s$(firstword $(VERIFY_SEEDS)) $(VERIFY_ARGS)

# three runs a roundabout (four when its probe is repeated), one at a time
verify-geometries: deps build
	$(PYTHON) scripts/verify_geometries.py --bin $(BUILD_DIR)/lanefree --out $(GEOMETRIES_DIR) \
	    $(if $(strip $(GEOMETRIES_SEEDS)),--seeds $(GEOMETRIES_SEEDS)) $(GEOMETRIES_ARGS)

# the ablation table (scripts/ablation.py, not part of make test): the paper profile, the
# default and the default minus each extension, on the rush hour seeds $(ABLATION_SEEDS), the
# dense burst and generated roundabouts, one simulation at a time, into $(ABLATION_DIR)
ablation: deps build
	$(PYTHON) scripts/ablation.py --binary $(BUILD_DIR)/lanefree --out $(ABLATION_DIR) \
	    --rush-seeds $(ABLATION_SEEDS) $(ABLATION_ARGS)

# the lone-vehicle bar over generated roundabouts, every count zero (exit 1 when it fails)
verify-lone: deps build
	./$(BUILD_DIR)/lanefree_tests --gtest_filter='Generated/LoneVehicles.*'

# lone trips on rings at the envelope's corners (exit 1 when a trip fails the bar)
verify-corners: deps build
	PYTHONPATH=$(PYTHONPATH_BUILD) $(PYTHON) scripts/verify_corners.py --out $(CORNERS_DIR) $(CORNERS_ARGS)

# sixty runs on a local Dask cluster; a second `make study` skips the finished ones
study: deps build
	PYTHONPATH=$(PYTHONPATH_BUILD) $(PYTHON) -m lanefree.sweep $(STUDY_SWEEP) \
	    $(if $(strip $(STUDY_WORKERS)),--workers $(STUDY_WORKERS))
	$(PYTHON) scripts/study_figure.py $(STUDY_DIR)

# the two policies' diagrams overlaid (runs made by `make run` and
# `make run SCENARIO=scenarios/etoile-rush-entering.toml`)
compare:
	$(PYTHON) scripts/macro_figures.py $(OUT) $(COMPARE) --out $(COMPARE_OUT)

bench: deps build
	@if [ ! -x $(BUILD_DIR)/lanefree_bench ]; then \
	  echo "make bench: $(BUILD_DIR)/lanefree_bench was not built (no bench/*.cpp?)" >&2; \
	  exit 1; \
	fi
	./$(BUILD_DIR)/lanefree_bench $(BENCH_ARGS)

format:
	@command -v clang-format >/dev/null || { echo "make format: clang-format not found" >&2; exit 1; }
	find $(FORMAT_DIRS) -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.cc' \) \
	     -print0 | xargs -0 -r clang-format -i

# Fails if any C++ source is not formatted (changes nothing).
format-check:
	@command -v clang-format >/dev/null || { echo "make format-check: clang-format not found" >&2; exit 1; }
	find $(FORMAT_DIRS) -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.cc' \) \
	     -print0 | xargs -0 -r clang-format --dry-run -Werror

clean:
	rm -rf $(BUILD_DIR) $(ASAN_DIR) $(TSAN_DIR)
	find scripts tests -type d -name __pycache__ -prune -exec rm -rf {} +
