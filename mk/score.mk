# score: benchmark section and the validation of its statistics against Python.
BENCHES += score

VALIDATIONS += score-validate
.PHONY: score-validate
# Recompute the SciPy/statsmodels/Monte-Carlo reference values written into the tests of
# lib/score/src/stats (skips when Python with scipy and statsmodels is missing).
score-validate:
	@if python3 -c "import scipy, statsmodels" 2>/dev/null; then \
	  python3 scripts/score/reference_stats.py | grep '^//'; \
	else echo "score-validate: python3 with scipy and statsmodels not found, skipped"; fi
