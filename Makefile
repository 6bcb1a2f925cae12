# cad2skill: the two commands of a fresh Debian 12 machine are `make run` and `make test`.
# Both install what is missing (scripts/install-deps.sh), configure and build first.

PRESET ?= default
BUILD_DIR := build
JOBS ?= $(shell nproc)
RUN_OUT ?= out/paper
RUN_SCENES ?= 4
RUN_VIEWS ?= 5

.PHONY: all deps configure build run pipeline test test-unit asan fuzz fuzz-build bench format clean

all: build

deps:
	@scripts/install-deps.sh

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build --preset $(PRESET) -j $(JOBS)

# The main job on the built-in default objects (the paper's six).
run: build
	./$(BUILD_DIR)/cad2skill generate --config configs/paper.yaml --scenes $(RUN_SCENES) --views $(RUN_VIEWS) --out $(RUN_OUT)
	@echo "Dataset: $(RUN_OUT)/data.yaml (images/, labels/, bop/ with depth and masks, report/)."
	@echo "Paper scale: make run RUN_SCENES=750 RUN_VIEWS=25 (or shard it: docs/dataset.md)"

# CAD files to a robot program in one run (docs/pipeline.md): dataset, training, validation, a
# simulated demonstration, imitation, plan and report (runs/quick/report/index.html).
pipeline: build
	./$(BUILD_DIR)/cad2skill pipeline --config configs/pipeline_quick.yaml --out runs/quick

# Every test: unit, end-to-end and repository checks, then 10,000 inputs of each fuzz target
# (from seed 1: the same inputs on every machine).
test: build fuzz-build
	@cd $(BUILD_DIR) && ctest -j $(JOBS) --output-on-failure
	@scripts/run-fuzz.sh 0 $(FUZZ_SMOKE_RUNS)

test-unit: build
	@cd $(BUILD_DIR) && ctest -j $(JOBS) --output-on-failure -L unit

# Address + undefined-behaviour sanitizer build of the unit tests.
asan: deps
	@cmake --preset asan >/dev/null
	@cmake --build --preset asan -j $(JOBS)
	@ctest --preset asan -j $(JOBS)

# libFuzzer targets (clang; fuzz/): build, then run each for FUZZ_SECONDS.
FUZZ_SECONDS ?= 300
FUZZ_SMOKE_RUNS ?= 10000
fuzz-build: deps
	@cmake --preset fuzz >/dev/null
	@cmake --build --preset fuzz -j $(JOBS)

fuzz: fuzz-build
	@scripts/run-fuzz.sh $(FUZZ_SECONDS)

bench: build
	./$(BUILD_DIR)/bench/bench_drop
	./$(BUILD_DIR)/bench/bench_render
	./$(BUILD_DIR)/bench/bench_denoise
	./$(BUILD_DIR)/bench/bench_generate
	./$(BUILD_DIR)/bench/bench_detect
	./$(BUILD_DIR)/bench/bench_raster

format:
	@scripts/check-format.sh clang-format --fix

clean:
	rm -rf $(BUILD_DIR) build-asan build-fuzz
