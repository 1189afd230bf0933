# HTML reports (issue 21 item 1, docs/report.md): the page of one recording in headless
# Chromium (scripts/report_browser_test.py, Python standard library; ~20 s). `make test`
# runs it; without chromium it prints `skipped` (.ci/run installs it).
#   make report-browser-test                          on the debug binaries
#   make report-browser-test REPORT_BIN=target/release
REPORT_BIN ?= $(or $(CARGO_TARGET_DIR),target)/debug

.PHONY: report-browser-test
test: report-browser-test

report-browser-test:
	@if [ "$(REPORT_BIN)" = "$(or $(CARGO_TARGET_DIR),target)/debug" ]; then $(CARGO) build --workspace --locked --quiet; fi
	@if command -v python3 > /dev/null; then python3 scripts/report_browser_test.py --bin $(REPORT_BIN); \
	else echo "report-browser-test: 0 passed, 0 failed (skipped: python3 not found)"; fi
