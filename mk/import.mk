# Importers (mocap-import, imu-import): benchmark section and full-data validation.
BENCHES += import

VALIDATIONS += import-validate
.PHONY: import-validate
# Every importer test, including the full recordings of ../shared/data when present.
import-validate:
	$(CARGO) test -p imutraj-import --lib -- --nocapture
