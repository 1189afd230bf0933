# dynamos-segment: benchmark section and the cohort validation against imu-sim truth.
#   make validate-segment   simulate the r2g cohort (mk/sim.mk: sim-r2g, typical noise,
#                           11 subjects × 3 trials × 25 tasks) and score the segmentation,
#                           published DynAMoS and with --refine 0.02; JSON in results/segment/
BENCHES += segment

SEGMENT_OUT ?= results/segment
SEGMENT_VALIDATE := $(RELEASE)/examples/validate

VALIDATIONS += validate-segment
.PHONY: validate-segment $(SEGMENT_VALIDATE)

$(SEGMENT_VALIDATE):
	$(CARGO) build --release --locked -p dynamos-segment --example validate

validate-segment: sim-r2g $(SEGMENT_VALIDATE)
	@mkdir -p $(SEGMENT_OUT)
	@echo "== DynAMoS as published (fixed:0.11, README merge rule)"
	$(SEGMENT_VALIDATE) $(SIM_OUT)/r2g --json $(SEGMENT_OUT)/validate-published.json 2> $(SEGMENT_OUT)/validate-published.log
	@echo "== with --refine 0.02"
	$(SEGMENT_VALIDATE) $(SIM_OUT)/r2g --refine 0.02 --json $(SEGMENT_OUT)/validate-refine.json 2> $(SEGMENT_OUT)/validate-refine.log
	@echo "== --merge-rule code"
	$(SEGMENT_VALIDATE) $(SIM_OUT)/r2g --merge-rule code --json $(SEGMENT_OUT)/validate-code-rule.json 2> $(SEGMENT_OUT)/validate-code-rule.log
	@echo "== --threshold otsu"
	$(SEGMENT_VALIDATE) $(SIM_OUT)/r2g --threshold otsu --json $(SEGMENT_OUT)/validate-otsu.json 2> $(SEGMENT_OUT)/validate-otsu.log
