# Quick start: `make run` (the main job on the default scenario) and `make test` (the whole suite).
# Each installs what is missing (Debian 12 packages, npm packages for the training view).
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_ARGS ?=
BIN := $(BUILD)/bin/angioforce

.PHONY: all deps deps-test configure build run test bench paper format clean

all: build

deps:
	@scripts/install-deps.sh build

deps-test:
	@scripts/install-deps.sh test

configure: deps
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

build: configure
	cmake --build $(BUILD) -j $(JOBS)

run: build
	@mkdir -p out
	$(BIN) simulate --scenario bend --out out/bend-trace.csv

test: deps-test
	@$(MAKE) --no-print-directory build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

bench: build
	@for b in $(BUILD)/bin/bench_*; do echo "== $$b"; $$b; done

format:
	clang-format -i $$(git ls-files '*.cpp' '*.hpp')

clean:
	rm -rf $(BUILD)
