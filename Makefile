# Quick start: `make run` (the main job on the default scenario) and `make test` (the whole suite).
# Each installs what is missing (Debian 12 packages, npm packages for the training view).
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_ARGS ?=
BIN := $(BUILD)/bin/angioforce

.PHONY: all deps deps-test configure build run test bench paper format clean fuzz check-sanitize

all: build

deps:
	@scripts/install-deps.sh build

deps-test:
	@scripts/install-deps.sh test

configure: deps
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

build: configure
	cmake --build $(BUILD) -j $(JOBS)

# the main job: the haptic session on the default scenario (aortic-arch) with the virtual
# device, the training view on http://127.0.0.1:8080; Ctrl-C ends it. RUN_ARGS adds options.
RUN_ARGS ?=
run: build
	$(BIN) run --scenario aortic-arch --device virtual $(RUN_ARGS)

# the paper's experiment (docs/calibration.md): reference, calibration, held-out validation
paper: build
	scripts/paper.sh

test: deps-test
	@$(MAKE) --no-print-directory build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# long fuzzing (docs/testing.md): every libFuzzer target of tests/fuzz for FUZZ_SECONDS each,
# in a clang build of its own ($(BUILD)/fuzz-build, shared with the suite's short runs)
FUZZ_SECONDS ?= 600
FUZZ_TARGETS ?= all
fuzz: deps-test
	tests/fuzz/run_fuzz.sh . $(BUILD)/fuzz-build build
	tests/fuzz/run_fuzz.sh . $(BUILD)/fuzz-build run $(FUZZ_SECONDS) $(FUZZ_TARGETS)

# the whole suite under ASan + UBSan, then the runtime and web tests under TSan, each in a
# build folder of its own (docs/testing.md says when to run it)
check-sanitize: deps-test
	scripts/check-sanitize.sh $(BUILD) $(JOBS)

bench: build
	@for b in $(BUILD)/bin/bench_*; do echo "== $$b"; $$b; done

format:
	clang-format -i $$(git ls-files '*.cpp' '*.hpp')

clean:
	rm -rf $(BUILD)
