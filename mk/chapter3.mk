# Chapter 3 reproduction: build the cohort, run the whole pipeline on every recording as one
# shell pipe of the tools (scripts/reconstruct.sh), score, tabulate, plot.
#
#   make chapter3                 IMU synthesised from REAL drinking kinematics (the default):
#                                 one thesis-protocol session (imu-sim session) per real Vicon
#                                 trial of the report participants ADL005, ADL007, ADL008
#   make chapter3-tune            the same on the tuning participants ADL001, ADL003, ADL004
#                                 (parameters are chosen there, never on the report split)
#   make chapter3 CH3_SOURCE=synthetic   the minimum-jerk simulator's cohort (imu-sim r2g),
#                                 11 subjects x 3 trials x 25 tasks: unit-test-grade only, its
#                                 movements follow the optimiser's own prior
#   make chapter3 CH3_TASKS=25    25 tasks per session, as in the thesis (default 10)
MAIN_JOBS += chapter3

CH3_SOURCE ?= real
CH3_SEED ?= 1
CH3_JOBS ?= $(shell nproc 2>/dev/null || echo 2)
# Extra flags for scripts/reconstruct.sh's front stage, e.g. CH3_PIPE='--zupt-flags --plain'.
CH3_PIPE ?=
# Accelerometer bias of the calibration fit: the thesis's eq. 2.3 (`six-mean`, imu-calibrate's
# default); `norm` is the measured alternative (results/chapter3/README.md).
CH3_ACC_BIAS ?= six-mean
CH3_EST := --est DDI=pos_ddi --est ZUPT=pos_zupt --est min-jerk=pos_mj --est optimised=pos_opt \
  --est imutraj-objective=pos_opt_imutraj

ifeq ($(CH3_SOURCE),real)
# ---------------------------------------------------------------- real kinematics (default)
CH3 ?= results/chapter3
CH3_TASKS ?= 10
# The thesis's BlueBuddy (LSM9DS1) modelled from its datasheet: BLE losses, turn-on bias that
# differs from the calibration session's, mounting offsets (docs/imu-sim.md).
CH3_NOISE ?= bluebuddy
CH3_SUBTITLE := synthesised from real kinematics
CH3_PARTICIPANTS ?= ADL005 ADL007 ADL008
CH3_DATA := testdata/ue_adl
CH3_SIM := $(CH3)/sim
CH3_RECS := $(sort $(foreach p,$(CH3_PARTICIPANTS),$(patsubst $(CH3_DATA)/%.ndjson.gz,%,$(wildcard $(CH3_DATA)/$(p)D[LR][0-9].ndjson.gz))))
CH3_TRAJ := $(foreach r,$(CH3_RECS),$(CH3)/recordings/$(r)/trajectories.ndjson)
CH3_DIAG := $(foreach r,$(CH3_RECS),$(CH3)/diagnosis/$(r).ndjson) $(foreach r,$(CH3_RECS),$(CH3)/floor/$(r).ndjson) \
  $(foreach r,$(CH3_RECS),$(CH3)/plain/$(r).ndjson)
# Leave-one-trial-out: the body measurements of trial ADLnnnDSk are the means over the same
# participant's other trials with the same arm (never the scored trial's own mocap).
ch3_others = $(filter-out $(1),$(filter $(shell echo $(1) | cut -c1-8)%,$(CH3_RECS)))

.PHONY: chapter3 chapter3-recordings chapter3-tune
.PRECIOUS: $(CH3_SIM)/%/meta.json $(CH3)/recordings/%/zupt.ndjson $(CH3)/subjects/%.json

# Disk (issue 21 item 4): once the README, the reports and the index are written, the streams
# they came from (the sessions, zupt.ndjson, trajectories.ndjson: ~2.9 GB for 31 sessions) are
# removed, unless KEEP=1; scores, tables, figures, stage reports and report.html stay. A later
# `make chapter3` is then a no-op until an input, a script or a tool is newer than the stamp
# $(CH3)/.compacted (then everything is rebuilt from the embedded trials).
KEEP ?=
CH3_TOOLS := $(addprefix $(RELEASE)/,imu-sim imu-calibrate vicon-align dynamos-segment orient zupt trajopt score imutraj-report)
ch3_fresh = test -f $(CH3)/.compacted && test -z "$$(find $(CH3_DATA) scripts mk $(CH3_TOOLS) -newer $(CH3)/.compacted 2>/dev/null | head -1)"

chapter3: build
	@if [ -z "$(KEEP)" ] && $(ch3_fresh); then \
	  echo "chapter3: $(CH3) is up to date (its streams were removed after use; make chapter3 KEEP=1 keeps them)"; \
	else rm -f $(CH3)/.compacted; \
	  $(MAKE) --no-print-directory -j$(CH3_JOBS) chapter3-recordings && \
	  $(MAKE) --no-print-directory $(CH3)/README.md $(CH3)/index.html && \
	  if [ -z "$(KEEP)" ]; then $(MAKE) --no-print-directory chapter3-compact; fi; fi

.PHONY: chapter3-compact
chapter3-compact:
	@rm -rf $(CH3_SIM) $(CH3)/recordings/*/zupt.ndjson $(CH3)/recordings/*/trajectories.ndjson
	@touch $(CH3)/.compacted
	@echo "chapter3: $(CH3) holds $$(du -sh $(CH3) | cut -f1) (streams removed; KEEP=1 keeps them)"

chapter3-tune: build
	@$(MAKE) --no-print-directory chapter3 CH3=$(or $(CH3_TUNE),results/chapter3_tune) CH3_PARTICIPANTS="ADL001 ADL003 ADL004"

chapter3-recordings: $(CH3_TRAJ) $(CH3_DIAG)

# $(call ch3_cal,NOISE,DIR): fit $@ on one calibration session of the cohort's sensor
# (same seed as every recording), simulated into DIR/calib.
define ch3_cal
	@mkdir -p $(2)
	@$(RELEASE)/imu-sim calib --out $(2)/calib --seed $(CH3_SEED) --noise $(1) > /dev/null
	@$(RELEASE)/imu-calibrate fit --acc-bias $(CH3_ACC_BIAS) --out $@ $(2)/calib/imu.ndjson
endef

# $(call ch3_session,DIR,NOISE): the session of real trial $* from $< into DIR: K tasks
# (subject = participant number, trial = arm + number).
define ch3_session
	@mkdir -p $(1)
	@gzip -dc $< > $(1)/source.ndjson
	@$(RELEASE)/imu-sim session --out $(1) --mocap $(1)/source.ndjson \
	  --markers O=O,X=X,Y=Y --x-toward H1,H2,H3,H4 --tasks $(CH3_TASKS) \
	  --seed $(CH3_SEED) --noise $(2) \
	  --subject $$(echo $* | cut -c4-6 | sed 's/^0*//') --trial $$(echo $* | cut -c8-) > /dev/null
	@rm $(1)/source.ndjson
endef

# $(call ch3_true_phases,SIM,CAL,WORK): the front stage on the session in SIM with the
# simulator's true phases, in WORK; only its score rows are kept, in $@.
define ch3_true_phases
	@scripts/reconstruct.sh --bin $(RELEASE) --stage front --imu $(1)/imu.ndjson --mocap $(1)/mocap.ndjson \
	  --cal $(2) --tasks $(CH3_TASKS) $(CH3_PIPE) --true-phases $(1)/truth.ndjson \
	  --out $(3) --label $* 2> $(3).log
	@$(RELEASE)/score --ref ref_task --est DDI=pos_ddi --est ZUPT=pos_zupt $(3)/zupt.ndjson > $@.tmp 2>> $(3).log
	@rm -rf $(3) && mv $@.tmp $@
endef

$(CH3)/cal.json:
	$(call ch3_cal,$(CH3_NOISE),$(CH3_SIM))

$(CH3_SIM)/%/meta.json: $(CH3_DATA)/%.ndjson.gz
	$(call ch3_session,$(CH3_SIM)/$*,$(CH3_NOISE))

$(CH3)/recordings/%/zupt.ndjson: $(CH3_SIM)/%/meta.json $(CH3)/cal.json
	@mkdir -p $(CH3)/recordings
	@scripts/reconstruct.sh --bin $(RELEASE) --stage front --imu $(CH3_SIM)/$*/imu.ndjson --mocap $(CH3_SIM)/$*/mocap.ndjson \
	  --cal $(CH3)/cal.json --tasks $(CH3_TASKS) $(CH3_PIPE) --out $(CH3)/recordings/$* --label $* 2> $(CH3)/recordings/$*.log \
	  || { cat $(CH3)/recordings/$*.log >&2; exit 1; }

.SECONDEXPANSION:
$(CH3)/subjects/%.json: $$(foreach o,$$(call ch3_others,$$*),$$(CH3)/recordings/$$(o)/zupt.ndjson)
	@mkdir -p $(CH3)/subjects
	@if [ -z "$^" ] || ! $(RELEASE)/trajopt measure $^ > $@.tmp 2> $@.log; then \
	  echo '{"unmeasured": "no other trial of this participant and arm has four phases in every task"}' > $@; \
	  rm -f $@.tmp; else mv $@.tmp $@; fi

$(CH3)/recordings/%/trajectories.ndjson: $(CH3)/recordings/%/zupt.ndjson $(CH3)/subjects/%.json
	@if grep -q unmeasured $(CH3)/subjects/$*.json; then cp $< $@; else \
	  scripts/reconstruct.sh --bin $(RELEASE) --stage back --subject $(CH3)/subjects/$*.json \
	  --out $(CH3)/recordings/$* --label $* 2>> $(CH3)/recordings/$*.log || { cat $(CH3)/recordings/$*.log >&2; exit 1; }; fi

# Diagnosis, not a result: the same pipe with the simulator's true phases (what the phases
# cost).
$(CH3)/diagnosis/%.ndjson: $(CH3_SIM)/%/meta.json $(CH3)/cal.json
	@mkdir -p $(CH3)/diagnosis
	$(call ch3_true_phases,$(CH3_SIM)/$*,$(CH3)/cal.json,$(CH3)/diagnosis/$*)

# The thesis's own ZUPT (`zupt --plain`: no de-drift) on the same stream, its score rows only,
# as method `pos_zupt_plain`, to set beside the thesis's ZUPT row.
$(CH3)/plain/%.ndjson: $(CH3)/recordings/%/zupt.ndjson
	@mkdir -p $(CH3)/plain
	@$(RELEASE)/zupt --plain $< 2> $@.log | sed 's/"pos_zupt":/"pos_zupt_plain":/' > $@.stream
	@$(RELEASE)/score --ref ref_task --est ZUPT-plain=pos_zupt_plain $@.stream 2>> $@.log \
	  | sed 's|"input":"[^"]*"|"input":"$(CH3)/recordings/$*/trajectories.ndjson"|' > $@.tmp
	@rm -f $@.stream && mv $@.tmp $@

# The floor: the same movements with an ideal sensor (--noise none, its own ideal calibration)
# and the true phases: what is left is the method's own error (integration, orientation).
$(CH3)/cal_ideal.json:
	$(call ch3_cal,none,$(CH3)/floor)

$(CH3)/floor/%.ndjson: $(CH3_DATA)/%.ndjson.gz $(CH3)/cal_ideal.json
	$(call ch3_session,$(CH3)/floor/$*/sim,none)
	$(call ch3_true_phases,$(CH3)/floor/$*/sim,$(CH3)/cal_ideal.json,$(CH3)/floor/$*)

# Issue 18's table, every row in one run (`make chapter3-stages`, report split, 186 runs, ~30 min on a shared 2-core machine; not
# part of `make`): the same sessions through the front stage with one change at a time, the
# ZUPT (and RTS) score rows of each in $(CH3)/stages/STAGE/, the table in $(CH3)/stages.md.
# Diagnoses with the simulator's truth (true phases, true orientation) are never results.
CH3_STAGES := defaults thesis true-phases true-phases-vqf vqf-detector true-phases-orientation
CH3_STAGE_FLAGS_defaults :=
CH3_STAGE_FLAGS_thesis := --align-flags "" --segment-flags "" --orient-flags "" --zupt-flags --plain
CH3_STAGE_FLAGS_true-phases := --true-phases TRUTH
CH3_STAGE_FLAGS_true-phases-vqf := --true-phases TRUTH --orient-flags "--method vqf-offline"
CH3_STAGE_FLAGS_vqf-detector := --orient-flags "--method vqf-offline" --zupt-flags "--zero-velocity detector"
CH3_STAGE_FLAGS_true-phases-orientation := --true-phases TRUTH --true-orientation TRUTH
CH3_STAGE_DESC := {"defaults": "README pipe (reconstruct.sh defaults)", \
  "thesis": "DynAMoS as published, Madgwick, plain ZUPT (the thesis)", \
  "true-phases": "true phases, project orientation (rest-anchored), linear ZUPT", \
  "true-phases-vqf": "true phases, VQF 6D offline, linear ZUPT", \
  "vqf-detector": "VQF 6D offline, Skog SHOE rest detector instead of the phases", \
  "true-phases-orientation": "true phases and true orientation (accelerometer errors left)"}
CH3_STAGE_ROWS := $(foreach s,$(CH3_STAGES),$(foreach r,$(CH3_RECS),$(CH3)/stages/$(s)/$(r).ndjson))
.PHONY: chapter3-stages
chapter3-stages: build
	@$(MAKE) --no-print-directory -j$(CH3_JOBS) $(CH3_STAGE_ROWS)
	@CH3_STAGE_DESC='$(CH3_STAGE_DESC)' IMUTRAJ_BIN=$(RELEASE) scripts/chapter3_stages.py $(CH3) $(CH3_STAGES) > $(CH3)/stages.md
	@cat $(CH3)/stages.md

$(CH3)/stages/%.ndjson: $(CH3_SIM)/$$(notdir $$*)/meta.json $(CH3)/cal.json
	@mkdir -p $(CH3)/stages/$(*D)
	@scripts/reconstruct.sh --bin $(RELEASE) --stage front --imu $(CH3_SIM)/$(*F)/imu.ndjson \
	  --mocap $(CH3_SIM)/$(*F)/mocap.ndjson --cal $(CH3)/cal.json --tasks $(CH3_TASKS) \
	  $(subst TRUTH,$(CH3_SIM)/$(*F)/truth.ndjson,$(CH3_STAGE_FLAGS_$(*D))) \
	  --out $(CH3)/stages/$*.work --label $(*F) 2> $(CH3)/stages/$*.log
	@$(RELEASE)/score --ref ref_task --est ZUPT=pos_zupt $$(grep -q '"pos_rts"' $(CH3)/stages/$*.work/zupt.ndjson && echo --est RTS=pos_rts) \
	  $(CH3)/stages/$*.work/zupt.ndjson > $@.tmp 2>> $(CH3)/stages/$*.log
	@rm -rf $(CH3)/stages/$*.work && mv $@.tmp $@

$(CH3)/README.md: $(CH3_TRAJ) $(CH3_DIAG) scripts/chapter3_report.sh scripts/chapter3_readme.py
	@IMUTRAJ_BIN=$(RELEASE) scripts/chapter3_report.sh --source real --tasks $(CH3_TASKS) --participants "$(CH3_PARTICIPANTS)" \
	  $(CH3) $(CH3_NOISE) $(CH3_SEED) $(CH3_TRAJ)

else
# ---------------------------------------------------------------- synthetic (imu-sim r2g)
CH3 ?= results/chapter3_synthetic
CH3_SUBJECTS ?= 11
CH3_TRIALS ?= 3
CH3_TASKS ?= 25
CH3_NOISE ?= typical
CH3_SUBTITLE := simulated
CH3_SIM := $(CH3)/sim

ch3_two = $(shell printf '%02d' $(1))
CH3_RECS := $(foreach s,$(shell seq $(CH3_SUBJECTS)),$(foreach t,$(shell seq $(CH3_TRIALS)),s$(call ch3_two,$(s))_t$(t)))
CH3_TRAJ := $(foreach r,$(CH3_RECS),$(CH3)/recordings/$(r)/trajectories.ndjson)

.PHONY: chapter3 chapter3-recordings
.PRECIOUS: $(CH3_SIM)/r2g/%/meta.json $(CH3)/recordings/%/zupt.ndjson $(CH3)/subjects/%.json

chapter3: build
	@$(MAKE) --no-print-directory -j$(CH3_JOBS) chapter3-recordings
	@$(MAKE) --no-print-directory $(CH3)/README.md $(CH3)/index.html

chapter3-recordings: $(CH3_TRAJ)

$(CH3)/cal.json:
	@mkdir -p $(CH3)
	$(RELEASE)/imu-sim calib --out $(CH3_SIM)/calib --seed $(CH3_SEED) --noise $(CH3_NOISE)
	$(RELEASE)/imu-calibrate fit --acc-bias $(CH3_ACC_BIAS) --out $@ $(CH3_SIM)/calib/imu.ndjson

$(CH3_SIM)/r2g/%/meta.json:
	@$(RELEASE)/imu-sim r2g --out $(CH3_SIM)/r2g --seed $(CH3_SEED) --noise $(CH3_NOISE) \
	  --subjects $(CH3_SUBJECTS) --trials $(CH3_TRIALS) --tasks $(CH3_TASKS) \
	  --subject $(firstword $(subst _t, ,$(patsubst s%,%,$*))) --trial $(lastword $(subst _t, ,$*))

$(CH3)/recordings/%/zupt.ndjson: $(CH3_SIM)/r2g/%/meta.json $(CH3)/cal.json
	@scripts/reconstruct.sh --bin $(RELEASE) --stage front --imu $(CH3_SIM)/r2g/$*/imu.ndjson --mocap $(CH3_SIM)/r2g/$*/mocap.ndjson \
	  --cal $(CH3)/cal.json --tasks $(CH3_TASKS) $(CH3_PIPE) --out $(CH3)/recordings/$* --label $*

# Per-subject means of the mocap displacement over all of the subject's trials (trajopt
# measure): the scored trials' own mocap, which is why this cohort is not a headline.
.SECONDEXPANSION:
$(CH3)/subjects/%.json: $$(foreach t,$$(shell seq $$(CH3_TRIALS)),$$(CH3)/recordings/%_t$$(t)/zupt.ndjson)
	@mkdir -p $(CH3)/subjects
	@$(RELEASE)/trajopt measure $^ > $@.tmp && mv $@.tmp $@

$(CH3)/recordings/%/trajectories.ndjson: $(CH3)/recordings/%/zupt.ndjson $$(CH3)/subjects/$$(firstword $$(subst _, ,$$*)).json
	@scripts/reconstruct.sh --bin $(RELEASE) --stage back --subject $(CH3)/subjects/$(firstword $(subst _, ,$*)).json \
	  --out $(CH3)/recordings/$* --label $*

$(CH3)/README.md: $(CH3_TRAJ) scripts/chapter3_report.sh
	@IMUTRAJ_BIN=$(RELEASE) scripts/chapter3_report.sh --source synthetic --tasks $(CH3_TASKS) $(CH3) $(CH3_NOISE) $(CH3_SEED) $(CH3_TRAJ)
endif

# HTML reports (issue 21 item 1, docs/report.md): one per recording, and the cohort's index.
CH3_REPORTS := $(patsubst %/trajectories.ndjson,%/report.html,$(CH3_TRAJ))
chapter3-recordings: $(CH3_REPORTS)
# After the README: chapter3_report.sh writes each recording's outcomes.ndjson, which the
# report shows.
$(CH3)/recordings/%/report.html: $(CH3)/recordings/%/trajectories.ndjson $(CH3)/README.md
	@$(RELEASE)/imutraj-report recording $(CH3)/recordings/$* --subtitle "$(CH3_SUBTITLE)" --out $@.tmp && mv $@.tmp $@
$(CH3)/index.html: $(CH3_REPORTS)
	@$(RELEASE)/imutraj-report index $(patsubst %/report.html,%,$(CH3_REPORTS)) --title "Chapter 3 cohort: $(CH3)" \
	  --subtitle "$(CH3_SUBTITLE)" --out $@
BENCHES += chapter3
