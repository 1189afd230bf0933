# Chapter 2 reproduction (issue 9): the workbench cart slides, simulated, through the tools.
#   make chapter2          results/chapter2/README.md, Table 2.1, figures (under a minute)
MAIN_JOBS += chapter2

CH2 ?= results/chapter2
CH2_SEED ?= 1
CH2_NOISE ?= typical

.PHONY: chapter2
chapter2: build
	@RELEASE=$(RELEASE) scripts/chapter2.sh $(CH2) $(CH2_SEED) $(CH2_NOISE)
