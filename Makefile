# imutraj — two commands do everything:
#   make        build, then run the main job (the chapter reproductions) on embedded data
#   make test   every test, then fmt and clippy
# Each area adds its own targets in mk/<area>.mk and appends to MAIN_JOBS / BENCHES /
# VALIDATIONS.

CARGO ?= cargo
RELEASE ?= $(or $(CARGO_TARGET_DIR),target)/release
MAIN_JOBS :=
BENCHES :=
VALIDATIONS :=

.PHONY: all build test unit lint bench validate clean

all: build main-jobs

-include mk/*.mk

main-jobs: build $(MAIN_JOBS)
	@echo "make: done ($(if $(MAIN_JOBS),$(MAIN_JOBS),build only))"

build:
	$(CARGO) build --release --workspace --locked

test: unit lint robustness

unit:
	$(CARGO) test --workspace --locked

lint:
	@python3 scripts/check_layout.py
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --locked -- -D warnings

bench: build
	@scripts/bench.sh $(BENCHES)

# Every validation against ground truth or peer outputs (simulated cohorts, shared data);
# each area appends its target to VALIDATIONS. Minutes to an hour: not part of make test.
validate: $(VALIDATIONS)
	@echo "make validate: done ($(VALIDATIONS))"

clean:
	$(CARGO) clean
	rm -rf results/*/tmp bench/tmp
