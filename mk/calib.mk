# imu-calibrate: throughput of `apply` in make bench (bench/calib.sh), and an end-to-end
# check of the CLI on imucal's example sessions (needs python3; imucal itself is optional:
# point IMUCAL_PATH at an unpacked imucal wheel to also check that imucal reads our files).
BENCHES += calib

VALIDATIONS += calib-validate
.PHONY: calib-validate
calib-validate: build
	@if command -v python3 > /dev/null; then python3 scripts/calib_validate.py; else echo "calib-validate: skipped (no python3)"; fi
