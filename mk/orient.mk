# orient and zupt: benchmark section and validation targets (numbers in docs/orient.md,
# docs/zupt.md).
BENCHES += orient

VALIDATIONS += orient-validate
.PHONY: orient-validate orient-ahrs orient-broad

orient-validate: orient-ahrs orient-broad zupt-cohort

# Madgwick against the Python ahrs package on the four BROAD trials (< 0.01° each).
orient-ahrs: build
	@for t in 02_undisturbed_slow_rotation_B 10_undisturbed_slow_translation_A \
	  14_undisturbed_slow_translation_with_breaks_B 21_undisturbed_fast_combined; do \
	  python3 scripts/compare_ahrs.py $$t || exit 1; done

# Inclination error against BROAD's optical truth per trial and β.
orient-broad: build
	@mkdir -p results/orient
	python3 scripts/broad_inclination.py --json results/orient/broad_inclination.json | tee results/orient/broad_inclination.md

# ZUPT vs DDI (and the gyroscope-bias options) on a simulated cohort, fed with the
# simulator's labels and calibration (docs/zupt.md). About 6 minutes on 2 cores.
.PHONY: zupt-cohort
zupt-cohort: build
	@mkdir -p results/zupt
	python3 scripts/zupt_cohort.py --subjects 11 --trials 1 --tasks 5 --seed 1 \
	  --out results/zupt/tmp/cohort_s1 --json results/zupt/cohort.json | tee results/zupt/cohort.md
