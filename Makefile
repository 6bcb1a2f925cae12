# cad2skill: the two commands of a fresh Debian 12 machine are `make run` and `make test`.
# Both install what is missing (scripts/install-deps.sh), configure and build first.

PRESET ?= default
BUILD_DIR := build
JOBS ?= $(shell nproc)
RUN_OUT ?= out/paper
RUN_SCENES ?= 4
RUN_VIEWS ?= 5

.PHONY: all deps configure build run test test-unit asan bench format clean

all: build

deps:
	@scripts/install-deps.sh

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build --preset $(PRESET) -j $(JOBS)

# The main job on the built-in default objects (the paper's six).
run: build
	./$(BUILD_DIR)/cad2skill drop --config configs/paper.yaml --scenes $(RUN_SCENES) --out $(RUN_OUT)/drop
	./$(BUILD_DIR)/cad2skill render --config configs/paper.yaml --views $(RUN_VIEWS) --scene $(RUN_OUT)/drop --out $(RUN_OUT)/render
	@echo "Settled poses: $(RUN_OUT)/drop (scene_NNNN.json). Images, depth, masks: $(RUN_OUT)/render (BOP layout)."
	@echo "Scale up: make run RUN_SCENES=750 RUN_VIEWS=25"

# Every test: unit, end-to-end and repository checks.
test: build
	@cd $(BUILD_DIR) && ctest -j $(JOBS) --output-on-failure

test-unit: build
	@cd $(BUILD_DIR) && ctest -j $(JOBS) --output-on-failure -L unit

# Address + undefined-behaviour sanitizer build of the unit tests.
asan: deps
	@cmake --preset asan >/dev/null
	@cmake --build --preset asan -j $(JOBS)
	@ctest --preset asan -j $(JOBS)

bench: build
	./$(BUILD_DIR)/bench/bench_drop
	./$(BUILD_DIR)/bench/bench_render

format:
	@scripts/check-format.sh clang-format --fix

clean:
	rm -rf $(BUILD_DIR) build-asan
