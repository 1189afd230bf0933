# vicon-align: benchmark section and the real-data validation (needs Python with scipy).
BENCHES += align

VALIDATIONS += align-validate
.PHONY: align-validate
align-validate: build
	@scripts/align_validate.sh
