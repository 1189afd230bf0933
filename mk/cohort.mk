# A cohort, not a file (issue 21 item 7): scripts/cohort.sh runs reconstruct.sh on every row of
# a manifest in parallel (make -j), resumably. `make test` runs scripts/cohort_test.sh on two
# short sessions (~5 s release, longer on the debug binaries).
COHORT_BIN ?= $(or $(CARGO_TARGET_DIR),target)/debug

.PHONY: cohort-test
test: cohort-test

cohort-test:
	@if [ "$(COHORT_BIN)" = "$(or $(CARGO_TARGET_DIR),target)/debug" ]; then $(CARGO) build --workspace --locked --quiet; fi
	@scripts/cohort_test.sh $(COHORT_BIN)

# The README's "Your own recordings" walk-through as a test (issue 20 item 7).
.PHONY: walkthrough-test
test: walkthrough-test

walkthrough-test:
	@if [ "$(COHORT_BIN)" = "$(or $(CARGO_TARGET_DIR),target)/debug" ]; then $(CARGO) build --workspace --locked --quiet; fi
	@scripts/walkthrough_test.sh $(COHORT_BIN)
