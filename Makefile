# sebic developer tasks. Every target creates the venv and installs (pinned) on first use.
VENV ?= .venv
PY = $(VENV)/bin/python
STAMP = $(VENV)/.installed
PYTEST_ARGS ?=

.DEFAULT_GOAL := help
.PHONY: help install test lint format docs derive report bench baseline encoders policy speed-policy basins robustness seeds seeds-push seeds-variants clean

help: ## List the targets
	@echo "Targets (VENV=$(VENV)):"
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*## "} {printf "  %-8s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml constraints.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install -U pip
	$(PY) -m pip install -c constraints.txt -e ".[dev]"
	touch $@

install: $(STAMP) ## Create the venv and install sebic[dev] from constraints.txt

test: $(STAMP) ## Lint and format check, check generated code is current, run pytest (extra args: PYTEST_ARGS=...)
	$(VENV)/bin/ruff check sebic tests bench notebooks
	$(VENV)/bin/ruff format --check sebic tests bench notebooks
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet --site-dir $$(mktemp -d)
	$(VENV)/bin/lint-imports
	$(VENV)/bin/sebic derive --check
	$(PY) -m pytest -q -n 2 $(PYTEST_ARGS)

lint: $(STAMP) ## ruff check and ruff format --check
	$(VENV)/bin/ruff check sebic tests bench notebooks
	$(VENV)/bin/ruff format --check sebic tests bench notebooks

format: $(STAMP) ## Format the code (ruff format) and apply ruff's safe fixes
	$(VENV)/bin/ruff format sebic tests bench notebooks
	$(VENV)/bin/ruff check --fix sebic tests bench notebooks

docs: $(STAMP) ## Build the documentation (docs/, mkdocs.yml) into site/, warnings as errors
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

derive: $(STAMP) ## Regenerate sebic/model/generated from the symbolic model
	$(VENV)/bin/sebic derive

report: $(STAMP) ## Build the report into report/ from the shipped artefacts (no study is run; see robustness, basins)
	$(VENV)/bin/sebic report --out report

baseline: $(STAMP) ## Regenerate the shipped baselines (both profiles; the realisable one also capped at 23.5 BW and on a ground of static friction 0.8), speed families, frontiers (fixed, co-designed, bounded co-designed), co-designed gaits and passive sweep
	$(VENV)/bin/sebic optimise --out sebic/data/baseline.json --no-figures
	$(VENV)/bin/sebic optimise --profile realisable --out sebic/data/baseline_realisable.json --no-figures
	$(VENV)/bin/sebic optimise --profile realisable --start survey --out sebic/data/gait_realisable_survey.json --no-figures
	$(VENV)/bin/sebic optimise --profile realisable --max-peak-bw 23.5 --out sebic/data/gait_realisable_capped.json --no-figures
	$(VENV)/bin/sebic optimise --profile examples/realisable_mu08.toml --out sebic/data/gait_realisable_mu08.json --no-figures
	$(VENV)/bin/sebic family --profile paper --speeds 0.5:2.5:0.1 --out sebic/data/speed_family_paper.json --quiet
	$(VENV)/bin/sebic family --profile realisable --speeds 0.5:2.5:0.1 --peak-caps 16,12 --out sebic/data/speed_family_realisable.json --quiet
	$(VENV)/bin/sebic frontier --profile realisable --caps 7:24:0.5 --out sebic/data/frontier_realisable.json --quiet
	$(VENV)/bin/sebic frontier --profile realisable --codesign k_hip,k_knee,b_hip,b_knee,rest_hip,rest_knee \
		--caps 3,4,5,6,7,8,9,10,12,16,20 --jobs 2 --out sebic/data/frontier_realisable_codesign.json --quiet
	$(VENV)/bin/sebic frontier --profile realisable --codesign k_hip,k_knee,b_hip,b_knee,rest_hip,rest_knee \
		--min-damping 0.5 --recovery 0.5 --caps 4,6,8,10,12,16,20 --jobs 2 \
		--out sebic/data/frontier_realisable_robust.json --quiet
	$(VENV)/bin/sebic optimise --out sebic/data/codesign.json --no-figures --max-iter 60 \
		--codesign k_hip,k_knee,b_hip,b_knee,rest_hip,rest_knee
	$(VENV)/bin/sebic optimise --profile realisable --out sebic/data/codesign_realisable_robust.json --no-figures \
		--codesign k_hip,k_knee,b_hip,b_knee,rest_hip,rest_knee --min-damping 0.5 --recovery 0.5
	$(VENV)/bin/sebic passive --out runs/passive --quiet && cp runs/passive/designs.json sebic/data/passive_designs.json

encoders: $(STAMP) ## Retrain the shipped state encoders (sebic/data/encoder_<profile>.pt; the realisable one around the survey gait, which the plain recipe's policies train on)
	$(VENV)/bin/sebic encoder --profile paper --out sebic/data/encoder_paper.pt
	$(VENV)/bin/sebic encoder --profile realisable --gait sebic/data/gait_realisable_survey.json \
		--out sebic/data/encoder_realisable.pt

policy: $(STAMP) ## Retrain the shipped policies (both profiles, each also extended by the push stage) and their training logs (sebic/data/policy*, training_*.json)
	# The paper profile's policy.pt and its warm/cold logs were trained with a failed stride's partial R_s
	# (examples/train_partial_survival.toml); its push-trained policy extends a default run (R_s = 0).
	rm -rf runs/policy runs/policy-cold runs/policy-default
	$(VENV)/bin/sebic train --config examples/train_partial_survival.toml --out runs/policy --quiet || test $$? -eq 1
	$(VENV)/bin/sebic train --config examples/train_partial_survival.toml --out runs/policy-cold --warm-start none --quiet || test $$? -eq 1
	cp runs/policy/policy.pt runs/policy/policy.json sebic/data/
	cp runs/policy/training.json sebic/data/training_warm.json
	cp runs/policy-cold/training.json sebic/data/training_cold.json
	$(VENV)/bin/sebic train --out runs/policy-default --quiet || test $$? -eq 1
	rm -rf runs/policy-push && cp -r runs/policy-default runs/policy-push
	$(VENV)/bin/sebic train --push --out runs/policy-push --quiet || test $$? -eq 1
	cp runs/policy-push/policy.pt sebic/data/policy_push.pt
	cp runs/policy-push/policy.json sebic/data/policy_push.json
	cp runs/policy-push/training.json sebic/data/training_push.json
	# The realisable profile's default training (sebic/data/train_realisable.toml): a residual on the LQR.
	rm -rf runs/policy-realisable
	$(VENV)/bin/sebic train --profile realisable --out runs/policy-realisable --quiet || test $$? -eq 1
	cp runs/policy-realisable/policy.pt sebic/data/policy_realisable.pt
	cp runs/policy-realisable/policy.json sebic/data/policy_realisable.json
	cp runs/policy-realisable/training.json sebic/data/training_realisable.json
	rm -rf runs/policy-realisable-push && cp -r runs/policy-realisable runs/policy-realisable-push
	$(VENV)/bin/sebic train --profile realisable --push --out runs/policy-realisable-push --quiet || test $$? -eq 1
	cp runs/policy-realisable-push/policy.pt sebic/data/policy_realisable_push.pt
	cp runs/policy-realisable-push/policy.json sebic/data/policy_realisable_push.json
	cp runs/policy-realisable-push/training.json sebic/data/training_realisable_push.json

speed-policy: $(STAMP) ## Train the realisable speed-conditioned policy (0.8-2.0 m/s), a residual of 0.1 on the gain schedule (examples/train_speed_residual_small.toml), on seeds 0-4, two at once; ship seed 0's (sebic/data/policy_realisable_speed.*) and each seed's tracking of 1.0 -> 1.8 -> 1.2 m/s (speed_tracking_realisable_seedN.json); then the residual of 0.25 with the library's learner (examples/train_speed_residual.toml; speed_tracking_realisable_residual025_seedN.json) and the same without the residual (examples/train_speed_conditioned.toml; speed_tracking_realisable_plain_seedN.json); about 2.5 h
	rm -rf runs/speed-residual runs/speed-residual025 runs/speed-plain
	$(VENV)/bin/sebic train --profile realisable --config examples/train_speed_residual_small.toml --seeds 0-4 --survival none \
		--out runs/speed-residual --quiet || test $$? -eq 1 || exit 1
	$(VENV)/bin/sebic train --profile realisable --config examples/train_speed_residual.toml --seeds 0-4 --survival none \
		--out runs/speed-residual025 --quiet || test $$? -eq 1 || exit 1
	$(VENV)/bin/sebic train --profile realisable --config examples/train_speed_conditioned.toml --seeds 0-4 --survival none \
		--out runs/speed-plain --quiet || test $$? -eq 1 || exit 1
	for s in 0 1 2 3 4; do \
		for run in residual: residual025:residual025_ plain:plain_; do \
			$(VENV)/bin/sebic evaluate runs/speed-$${run%%:*}/seed-$$s/policy.pt --profile realisable --vref-schedule 1.0,1.8,1.2 \
				--out sebic/data/speed_tracking_realisable_$${run#*:}seed$$s.json || test $$? -eq 1 || exit 1; \
		done; \
	done
	cp runs/speed-residual/seed-0/policy.pt sebic/data/policy_realisable_speed.pt
	cp runs/speed-residual/seed-0/policy.json sebic/data/policy_realisable_speed.json

basins: $(STAMP) ## Regenerate the shipped basins of attraction (both profiles: open loop, LQR, MPC, RL, RL+push; sebic/data/basins_*.json; then the realisable lookahead's on 400 touchdowns, about 1 h on 2 cores: basins_realisable_lookahead.json; then the realisable gait capped at 23.5 BW's open loop, LQR, MPC and lookahead on 400, about 1 h on one core: basins_realisable_capped.json)
	for p in paper realisable; do \
		$(VENV)/bin/sebic basins --profile $$p --controllers open-loop,lqr,mpc,rl,rl-push \
			--samples 2000 --seed 0 \
			--out runs/basins-$$p --overwrite --quiet && cp runs/basins-$$p/basins.json sebic/data/basins_$$p.json || exit 1; \
	done
	$(VENV)/bin/sebic basins --profile realisable --controllers lookahead --samples 400 --seed 0 \
		--out runs/basins-realisable-lookahead --overwrite --quiet
	cp runs/basins-realisable-lookahead/basins.json sebic/data/basins_realisable_lookahead.json
	$(VENV)/bin/sebic basins --profile realisable --gait sebic/data/gait_realisable_capped.json \
		--controllers open-loop,lqr,mpc,lookahead --samples 400 --seed 0 --jobs 1 \
		--out runs/basins-realisable-capped --overwrite --quiet
	cp runs/basins-realisable-capped/basins.json sebic/data/basins_realisable_capped.json

robustness: $(STAMP) ## Regenerate the shipped robustness studies (both profiles: open loop, LQR, MPC, lookahead, RL, RL+push; sebic/data/robustness_*.json; about 1 h each on 2 cores, most of it the lookahead's searches; then each profile's push observer run apart, robustness_*_observer.json, which the report joins to it, about 1 h each on one core; each profile's guarded observer (the observer with a speed guard), robustness_*_guarded.json, joined the same way, about 15 min each; then the realisable bounded co-designed gait's open loop and LQR, 1 min; the realisable gait capped at 23.5 BW's open loop, LQR, MPC and lookahead; then each profile's lookahead beside the oracle, the lookahead told the push, on the paper's cases: robustness_*_oracle.json; on the paper profile also the planner, the oracle planning each vanishing push's whole recovery, about 1 h more)
	for p in paper realisable; do \
		$(VENV)/bin/sebic robustness --profile $$p --controllers open-loop,lqr,mpc,lookahead,rl,rl-push \
			--out runs/robustness-$$p --overwrite --quiet && cp runs/robustness-$$p/robustness.json sebic/data/robustness_$$p.json || exit 1; \
		$(VENV)/bin/sebic robustness --profile $$p --controllers observer --policy none \
			--out runs/robustness-$$p-observer --overwrite --quiet \
			&& cp runs/robustness-$$p-observer/robustness.json sebic/data/robustness_$${p}_observer.json || exit 1; \
	done
	for p in paper realisable; do \
		$(VENV)/bin/sebic robustness --profile $$p --controllers guarded --policy none --jobs 2 \
			--out runs/robustness-$$p-guarded --overwrite --quiet \
			&& cp runs/robustness-$$p-guarded/robustness.json sebic/data/robustness_$${p}_guarded.json || exit 1; \
	done
	$(VENV)/bin/sebic robustness --profile realisable --gait sebic/data/codesign_realisable_robust.json \
		--controllers open-loop,lqr --out runs/robustness-realisable-codesign --overwrite --quiet
	cp runs/robustness-realisable-codesign/robustness.json sebic/data/robustness_realisable_codesign.json
	$(VENV)/bin/sebic robustness --profile realisable --gait sebic/data/gait_realisable_capped.json \
		--controllers open-loop,lqr,mpc,lookahead --policy none --out runs/robustness-realisable-capped --overwrite --quiet
	cp runs/robustness-realisable-capped/robustness.json sebic/data/robustness_realisable_capped.json
	$(VENV)/bin/sebic robustness --profile paper --controllers lookahead,oracle,planner --policy none --cases-only \
		--out runs/robustness-paper-oracle --overwrite --quiet
	cp runs/robustness-paper-oracle/robustness.json sebic/data/robustness_paper_oracle.json
	$(VENV)/bin/sebic robustness --profile realisable --controllers lookahead,oracle --policy none --cases-only \
		--out runs/robustness-realisable-oracle --overwrite --quiet
	cp runs/robustness-realisable-oracle/robustness.json sebic/data/robustness_realisable_oracle.json

seeds: $(STAMP) ## Train 5 seeds of each profile's default config (runs/seeds-<profile>), and of the realisable profile's earlier one, plain TD3 from the survey gait (runs/seeds-realisable-plain); ship the summaries (sebic/data/seeds_<profile>.json, seeds_realisable_plain.json)
	for profile in paper realisable; do \
		$(VENV)/bin/sebic train --profile $$profile --seeds 0-4 --survival full --out runs/seeds-$$profile --quiet || test $$? -eq 1 || exit 1; \
		cp runs/seeds-$$profile/seeds.json sebic/data/seeds_$$profile.json || exit 1; \
	done
	$(VENV)/bin/sebic train --profile realisable --config examples/train_plain.toml --warm-start sebic/data/gait_realisable_survey.json \
		--seeds 0-4 --survival full --out runs/seeds-realisable-plain --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-plain/seeds.json sebic/data/seeds_realisable_plain.json

seeds-push: $(STAMP) ## Train on each seed of each profile's default study (make seeds: runs/seeds-<profile>) with the push stage; ship sebic/data/seeds_<profile>_push.json
	for profile in paper realisable; do \
		test -f runs/seeds-$$profile/seeds.json || { echo "runs/seeds-$$profile/seeds.json missing: run make seeds first"; exit 1; }; \
		rm -rf runs/seeds-$$profile-push && cp -r runs/seeds-$$profile runs/seeds-$$profile-push; \
		$(VENV)/bin/sebic train --profile $$profile --seeds 0-4 --push --survival full --out runs/seeds-$$profile-push --quiet || test $$? -eq 1 || exit 1; \
		cp runs/seeds-$$profile-push/seeds.json sebic/data/seeds_$${profile}_push.json || exit 1; \
	done

seeds-variants: $(STAMP) ## Train the cold start (5 realisable seeds, 5 paper seeds), 5 paper seeds of the partial failed-stride R_s and 5 realisable seeds each of the short warm start, its two changes alone, the fast learner and the encoded state, 5 realisable seeds with slips simulated instead of ending the episode and 5 each of it, of the fast learner and of the fast learner as a residual on the LQR and of that residual with the short warm start (no robustness study) on a ground of static friction 0.8 (examples/realisable_mu08.toml), then 5 realisable seeds of the default (the short-warm-start residual) cold and 5 of it fed the encoded state; the realisable variants but the last three change the plain recipe (examples/train_plain.toml); ship sebic/data/seeds_<profile>_{cold,partial,short,skip,demos,fast,encoded,slips,mu08,mu08_fast,mu08_residual,mu08_residual_short,residual_cold,encoded_residual}.json
	$(VENV)/bin/sebic train --profile realisable --config examples/train_plain.toml --warm-start none --seeds 0-4 --survival full --out runs/seeds-realisable-cold --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-cold/seeds.json sebic/data/seeds_realisable_cold.json
	$(VENV)/bin/sebic train --profile paper --warm-start none --seeds 0-4 --survival full --out runs/seeds-paper-cold --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-paper-cold/seeds.json sebic/data/seeds_paper_cold.json
	$(VENV)/bin/sebic train --profile paper --config examples/train_partial_survival.toml --seeds 0-4 --survival full --out runs/seeds-paper-partial --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-paper-partial/seeds.json sebic/data/seeds_paper_partial.json
	$(VENV)/bin/sebic train --profile realisable --warm-start sebic/data/gait_realisable_survey.json --config examples/train_short_warm_start.toml \
		--seeds 0-4 --survival full --out runs/seeds-realisable-short --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-short/seeds.json sebic/data/seeds_realisable_short.json
	for v in skip:skip_phase1 demos:few_demonstrations; do \
		$(VENV)/bin/sebic train --profile realisable --warm-start sebic/data/gait_realisable_survey.json --config examples/train_$${v#*:}.toml \
			--seeds 0-4 --survival full --out runs/seeds-realisable-$${v%%:*} --quiet || test $$? -eq 1 || exit 1; \
		cp runs/seeds-realisable-$${v%%:*}/seeds.json sebic/data/seeds_realisable_$${v%%:*}.json || exit 1; \
	done
	$(VENV)/bin/sebic train --profile realisable --warm-start sebic/data/gait_realisable_survey.json --config examples/train_fast.toml \
		--seeds 0-4 --survival full --out runs/seeds-realisable-fast --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-fast/seeds.json sebic/data/seeds_realisable_fast.json
	$(VENV)/bin/sebic train --profile realisable --warm-start sebic/data/gait_realisable_survey.json --config examples/train_fast.toml \
		--encoder shipped --seeds 0-4 --survival full --out runs/seeds-realisable-encoded --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-encoded/seeds.json sebic/data/seeds_realisable_encoded.json
	$(VENV)/bin/sebic train --profile realisable --warm-start sebic/data/gait_realisable_survey.json --config examples/train_slips_simulated.toml \
		--seeds 0-4 --survival full --out runs/seeds-realisable-slips --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-slips/seeds.json sebic/data/seeds_realisable_slips.json
	$(VENV)/bin/sebic train --profile examples/realisable_mu08.toml --config examples/train_slips_simulated.toml \
		--seeds 0-4 --survival full --out runs/seeds-realisable-mu08 --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-mu08/seeds.json sebic/data/seeds_realisable_mu08.json
	$(VENV)/bin/sebic train --profile examples/realisable_mu08.toml --config examples/train_fast_slips_simulated.toml \
		--seeds 0-4 --survival full --out runs/seeds-realisable-mu08-fast --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-mu08-fast/seeds.json sebic/data/seeds_realisable_mu08_fast.json
	$(VENV)/bin/sebic train --profile examples/realisable_mu08.toml --config examples/train_fast_residual.toml \
		--seeds 0-4 --survival none --out runs/seeds-realisable-mu08-residual --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-mu08-residual/seeds.json sebic/data/seeds_realisable_mu08_residual.json
	$(VENV)/bin/sebic train --profile examples/realisable_mu08.toml \
		--seeds 0-4 --survival full --out runs/seeds-realisable-mu08-residual-short --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-mu08-residual-short/seeds.json sebic/data/seeds_realisable_mu08_residual_short.json
	$(VENV)/bin/sebic train --profile realisable \
		--warm-start none --seeds 0-4 --survival full --out runs/seeds-realisable-residual-cold --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-residual-cold/seeds.json sebic/data/seeds_realisable_residual_cold.json
	$(VENV)/bin/sebic train --profile realisable --encoder shipped \
		--seeds 0-4 --survival full --out runs/seeds-realisable-encoded-residual --quiet || test $$? -eq 1 || exit 1
	cp runs/seeds-realisable-encoded-residual/seeds.json sebic/data/seeds_realisable_encoded_residual.json

bench: $(STAMP) ## Run the benchmarks (bench/__main__.py)
	$(PY) -m bench

clean: ## Remove the venv, caches, report/ and site/
	rm -rf $(VENV) report site build .pytest_cache .ruff_cache .hypothesis *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
