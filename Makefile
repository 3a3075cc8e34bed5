# Self-documenting: every target with a `## ` comment shows up in `make help`.
SHELL := /bin/bash
.DEFAULT_GOAL := help

VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
STAMP  := $(VENV)/.installed
TORCH  ?= torch==2.13.0

.PHONY: help install gl dataset dataset-extra default-model default-model-outputs train sweep ablation report robustness size demo test \
	test-full lint bench clean

help: ## list the targets, one line each
	@grep -hE '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | \
	  awk 'BEGIN {FS = ":.*?## "}; {printf "  \033[36m%-13s\033[0m %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	@# the CPU build of torch first, pinned, so nothing pulls a CUDA build over it
	$(PIP) install -q $(TORCH)
	@# pose (movement) too: every test runs, the DeepLabCut and SLEAP readers' included
	$(PIP) install -q -e '.[dev,pose]'
	@touch $(STAMP)

install: $(STAMP) ## create .venv with the CPU build of torch and the package (idempotent)

gl: ## best effort: the OSMesa library MuJoCo needs to render offscreen on the CPU
	@ldconfig -p 2>/dev/null | grep -q libOSMesa || \
	  { command -v apt-get >/dev/null && \
	    { apt-get install -y -q libosmesa6 >/dev/null 2>&1 || \
	      { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q libosmesa6 >/dev/null 2>&1; }; } ; } || \
	  echo "note: libosmesa6 not installed; renders fall back to matplotlib"

dataset: install ## generate the four full datasets into data/ (1000 episodes each)
	@# one file after another, each over all cores (workers=0); ARGS pass through (e.g. seed=1)
	for d in fixed dynamic multi_fixed multi_dynamic; do \
	  $(PY) -m arms dataset=$$d workers=0 overwrite=true $(ARGS) || exit 1; \
	done

dataset-extra: install ## evaluation sets: 6-12-link chains, 3- and 4-arm scenes, free bases
	$(PY) -m arms dataset=scaling workers=0 overwrite=true $(ARGS) || exit 1
	$(PY) -m arms dataset=multi3_fixed workers=0 overwrite=true $(ARGS) || exit 1
	$(PY) -m arms dataset=multi4_fixed workers=0 overwrite=true $(ARGS) || exit 1
	$(PY) -m arms dataset=fixed free_base=true out=data/fixed_free.h5 workers=0 \
	  overwrite=true $(ARGS)

default-model: install ## retrain the shipped relational.pt (about four hours on 2 cores)
	@# three trainings of one network, joined into one file (docs/models.md): the weights for
	@# 2-D scenes with rigid parts (six planar files: fixed and sliding lengths, sliding links
	@# of a second law, hinges driven by one sine each, the stiff chains); for 2-D scenes with
	@# no rigid part (3-D motion through one camera), the same six files with fixed and sliding
	@# spatial arms and walking bodies through tilted cameras and 2-D scenes of independent
	@# movers; and for 3-D scenes (but a planar mechanism's, which the first weights read), the
	@# six files as 3-D keypoints (z = 0) with fixed and sliding spatial arms, walking bodies and
	@# independent movers in 3-D
	$(PY) -m arms dataset=fixed workers=0 overwrite=true
	@# sliding links at the periods of 1-2 per episode too, beside make dataset's 4-8
	$(PY) -m arms dataset=dynamic slide_cycles=[1,2] out=data/dynamic_slow.h5 workers=0 overwrite=true
	$(PY) -m arms dataset=stiff workers=0 overwrite=true
	$(PY) -m arms dataset=dynamic slide_law=waves out=data/dynamic_waves.h5 workers=0 overwrite=true
	$(PY) -m arms dataset=fixed drive=joints out=data/fixed_joints.h5 workers=0 overwrite=true
	$(PY) -m arms dataset=dynamic drive=joints slide_law=waves out=data/dynamic_joints_waves.h5 \
	  workers=0 overwrite=true
	$(PY) -m arms dataset=spatial_fixed camera=tilted out=data/spatial_fixed_tilted.h5 \
	  workers=0 overwrite=true
	$(PY) -m arms dataset=spatial_dynamic camera=tilted seed=2 out=data/spatial_dynamic_tilted_s2.h5 \
	  workers=0 overwrite=true
	@# half of the people with a spine and neck base that keep still, half with still collar
	@# bones (as in a captured walk: pelvis, hips, thorax, neck and shoulders one rigid part),
	@# half with the thorax keypoint low on the chest (as a motion-capture chest joint)
	$(PY) -m arms dataset=bodies camera=tilted 'camera.tilt=[20,89]' seed=1 \
	  dataset.still_trunk=0.5 dataset.still_girdle=0.5 dataset.low_thorax=0.5 \
	  out=data/bodies_camera_trunks.h5 workers=0 overwrite=true
	$(PY) -m structure_learning.data.synthetic data/movers_2d.h5 --dim 2 --per-kind 100
	$(PY) -m arms dataset=spatial_fixed seed=2 out=data/spatial_fixed_s2.h5 workers=0 overwrite=true
	$(PY) -m arms dataset=spatial_dynamic seed=2 out=data/spatial_dynamic_s2.h5 workers=0 \
	  overwrite=true
	$(PY) -m arms dataset=bodies workers=0 overwrite=true
	$(PY) -m structure_learning.data.synthetic data/movers_3d.h5 --dim 3 --per-kind 100 --seed 1
	$(PY) -m arms combine data/fixed.h5 data/dynamic_slow.h5 data/dynamic_waves.h5 data/stiff.h5 \
	  data/fixed_joints.h5 data/dynamic_joints_waves.h5 out=data/default_mix.h5 overwrite=true
	$(PY) -m arms combine data/fixed.h5 data/dynamic_slow.h5 data/dynamic_waves.h5 data/stiff.h5 \
	  data/fixed_joints.h5 data/dynamic_joints_waves.h5 data/spatial_fixed_tilted.h5 \
	  data/spatial_dynamic_tilted_s2.h5 data/bodies_camera_trunks.h5 data/movers_2d.h5 \
	  out=data/default_mix_projected.h5 overwrite=true
	$(PY) -m arms combine data/fixed.h5 data/dynamic_slow.h5 data/dynamic_waves.h5 data/stiff.h5 \
	  data/fixed_joints.h5 data/dynamic_joints_waves.h5 data/spatial_fixed_s2.h5 \
	  data/spatial_dynamic_s2.h5 data/bodies.h5 data/movers_3d.h5 \
	  out=data/default_mix_spatial.h5 lift=true overwrite=true
	$(PY) train.py model=relational data.file=default_mix.h5 data.split=unseen augment.noise=0.05 \
	  augment.merge=0.5 seed=0 trainer=quick trainer.max_epochs=10 threads=1 \
	  hydra.run.dir=outputs/default_model_planar
	@# the projected and spatial weights see three times the planar weights' batches (150 an
	@# epoch): with 50 their validation F1 was still rising at the last epoch
	$(PY) train.py model=relational data.file=default_mix_projected.h5 data.split=unseen \
	  augment.noise=0.05 augment.merge=0.5 seed=0 trainer=quick trainer.max_epochs=10 \
	  trainer.limit_train_batches=150 threads=2 hydra.run.dir=outputs/default_model_projected
	$(PY) train.py model=relational data.file=default_mix_spatial.h5 data.split=unseen \
	  augment.noise=0.05 augment.merge=0.5 seed=0 trainer=quick trainer.max_epochs=10 \
	  trainer.limit_train_batches=150 threads=2 hydra.run.dir=outputs/default_model_spatial
	$(VENV)/bin/structure-learning export outputs/default_model_planar \
	  --out outputs/default_model_planar/planar.pt
	$(VENV)/bin/structure-learning export outputs/default_model_projected \
	  --out outputs/default_model_projected/projected.pt
	$(VENV)/bin/structure-learning export outputs/default_model_spatial \
	  --out outputs/default_model_spatial/spatial.pt
	$(VENV)/bin/structure-learning join outputs/default_model_planar/planar.pt \
	  outputs/default_model_projected/projected.pt --spatial outputs/default_model_spatial/spatial.pt \
	  --out structure_learning/pretrained/relational.pt

train: install ## one training run (pass ARGS="model=transformer data=unseen")
	$(PY) train.py $(ARGS)

RECORDS ?= docs/results/records
JOBS    ?= 2

sweep: install ## Tables 5.1-5.3: 22 cells x SEEDS (default range(10)), JOBS side by side; resumable
	@# each run leaves its record in $(RECORDS) and a run whose record exists is skipped, so
	@# the sweep can be spread over sittings; commit the records as they land
	for t in table_5_1 table_5_2 table_5_3; do \
	  $(PY) train.py -m experiment=$$t seed='$(or $(SEEDS),range(10))' records=$(RECORDS) \
	    hydra/launcher=joblib hydra.launcher.n_jobs=$(JOBS) $(ARGS) || exit 1; \
	done

ablation: install ## the ablation of docs/results.md: its runs not yet recorded (JOBS side by side), then its table
	$(PY) -m structure_learning.reporting.ablation --run --jobs $(JOBS)
	$(PY) -m structure_learning.reporting.ablation --write

report: install ## the docs' thesis tables from the run records, and reports/ (tables, figures)
	$(PY) -m structure_learning.reporting.docs_tables $(RECORDS) --write
	$(PY) -m structure_learning.reporting.report $(RECORDS) $(RUNS) --out reports

robustness: install ## F1 of finished runs (RUNS="dir ...") against noise, missing keypoints, T
	$(PY) -m structure_learning.reporting.robustness noise $(RUNS) --out reports/robustness
	$(PY) -m structure_learning.reporting.robustness missing $(RUNS) --out reports/missing
	$(PY) -m structure_learning.reporting.robustness frames $(RUNS) --out reports/frames

size: install ## F1 of finished runs (RUNS="dir ...") on longer arms and more arms, by K
	$(PY) -m structure_learning.reporting.robustness size $(RUNS) --out reports/size \
	  --data data/scaling.h5 data/multi3_fixed.h5 data/multi4_fixed.h5

demo: install gl ## the main job on a small default: data, two models, report (about 1.5 min on 2 cores)
	$(PY) -m structure_learning.reporting.demo $(ARGS)

test: install gl ## lint and the fast test suite (what .ci/run calls)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest

test-full: install gl ## every test, slow ones included
	$(PY) -m pytest -m 'slow or not slow'

lint: install ## ruff check and format check
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

MODEL ?= structure_learning/pretrained/relational.pt
TAG ?= shipped
BVH ?= /work/shared/data/mocap/cmu_131_02.bvh
default-model-outputs: install ## the outputs of docs/results/default_model/ for one packaged file (MODEL=, TAG=; about 6 min)
	@# the commands of docs/results/default_model/README.md, two at a time, each into
	@# STEM_$(TAG).txt; with TAG=shipped the figures of docs/results.md too. Then
	@# python -m structure_learning.reporting.default_model_tables --write
	@missing=""; for f in fixed dynamic spatial_fixed spatial_dynamic spatial_fixed_tilted_s3 \
	  spatial_dynamic_tilted bodies_s7 humans_camera_s9 humans_still_camera_s9 \
	  humans_moves_camera_s9 humans_stiff_camera_s9 bodies_camera; do \
	  [ -f data/$$f.h5 ] || missing="$$missing data/$$f.h5"; done; \
	[ -f "$(BVH)" ] || missing="$$missing $(BVH) (BVH=)"; [ -f "$(MODEL)" ] || missing="$$missing $(MODEL)"; \
	if [ -n "$$missing" ]; then echo "error: missing$$missing (their commands: docs/results/default_model/README.md)" >&2; exit 2; fi
	@O=docs/results/default_model; M=$(MODEL); T=$(TAG); P="$(PY)"; W=$(BVH); \
	fig() { [ "$$T" = shipped ] && echo "--figure $$1"; true; }; \
	( set -e; $$P -m bench.mocap $$W --model $$M > $$O/mocap_$$T.txt; \
	  $$P -m bench.mocap --people 100 --big-moves 0.5 --model $$M > $$O/mocap_people_$$T.txt; \
	  $$P -m bench.mocap --people 100 --still-trunk 1 --still-girdle 1 --model $$M > $$O/mocap_people_still_$$T.txt; \
	  $$P -m bench.mocap --people 100 --still-trunk 1 --still-girdle 1 --low-thorax 1 --model $$M > $$O/mocap_people_low_$$T.txt; \
	  $$P -m bench.mocap --people 100 --big-moves 0.5 --high-pelvis 1 --model $$M > $$O/mocap_people_pelvis_$$T.txt; \
	  $$P -m bench.structureless --model $$M > $$O/structureless_$$T.txt; \
	  $$P -m bench.calibration --model $$M $$(fig docs/img/reliability_relational.png) > $$O/calibration_$$T.txt; \
	  $$P -m bench.files data/fixed.h5 data/dynamic.h5 --noise 0 0.01 --episodes 125 --checkpoint $$M > $$O/files_$$T.txt; \
	  $$P -m bench.views --data data/fixed.h5 --episodes 60 --tilts 0 30 60 --perspective 0 0.3 --noise 0 --checkpoint $$M > $$O/views_$$T.txt; \
	  $$P -m bench.chains $$M > $$O/chains_$$T.txt; \
	  $$P -m bench.views --episodes 125 --noise 0 0.01 0.03 --checkpoint $$M $$(fig docs/results/views/f1_against_tilt_fixed.png) > $$O/tilts_fixed_$$T.txt; \
	  $$P -m bench.files data/spatial_fixed_tilted_s3.h5 data/spatial_dynamic_tilted.h5 --noise 0 0.01 --episodes 125 --checkpoint $$M > $$O/files_spatial_$$T.txt ) 2>/dev/null & a=$$!; \
	( set -e; $$P -m bench.views --data data/dynamic.h5 --episodes 60 --tilts 0 30 60 --perspective 0 0.3 --noise 0.01 0.03 --checkpoint $$M > $$O/views_dynamic_$$T.txt; \
	  $$P -m bench.files data/bodies_s7.h5 data/spatial_fixed.h5 data/spatial_dynamic.h5 --noise 0 0.01 0.03 --episodes 125 --checkpoint $$M > $$O/files_3d_$$T.txt; \
	  $$P -m bench.files data/fixed.h5 data/dynamic.h5 --lift --noise 0 0.01 0.03 --episodes 125 --checkpoint $$M > $$O/files_lifted_$$T.txt; \
	  $$P -m bench.views --data data/dynamic.h5 --episodes 125 --noise 0 0.01 0.03 --checkpoint $$M $$(fig docs/results/views/f1_against_tilt_dynamic.png) > $$O/tilts_dynamic_$$T.txt; \
	  $$P -m bench.views --data data/spatial_fixed.h5 --episodes 125 --noise 0 0.01 0.03 --checkpoint $$M $$(fig docs/results/views/f1_against_tilt_spatial_fixed.png) > $$O/tilts_spatial_fixed_$$T.txt; \
	  $$P -m bench.files data/humans_camera_s9.h5:all data/humans_still_camera_s9.h5:all data/humans_moves_camera_s9.h5:all data/humans_stiff_camera_s9.h5:all --noise 0 0.01 --episodes 150 --checkpoint $$M > $$O/files_humans_$$T.txt; \
	  $$P -m bench.diagnostics.view_objective data/fixed.h5 data/dynamic.h5 data/spatial_fixed_tilted_s3.h5 data/spatial_dynamic_tilted.h5 data/bodies_camera.h5 --episodes 80 --f1 --checkpoint $$M > $$O/view_cue_$$T.txt; \
	  for a in "--frames 100" "--frames 400" "--fps 60"; do echo "== python -m bench.mocap $$W $$a"; \
	    $$P -m bench.mocap $$W $$a --model $$M; done > $$O/mocap_variants_$$T.txt ) 2>/dev/null & b=$$!; \
	wait $$a; ra=$$?; wait $$b; rb=$$?; \
	if [ $$ra -ne 0 ] || [ $$rb -ne 0 ]; then echo "error: a bench command failed (run it by hand to see why)" >&2; exit 1; fi; \
	echo "wrote $$O/*_$$T.txt"

bench: install ## the benchmarks with the arguments of the docs' figures, each output into reports/bench/ (long; not in test)
	@# speed (side by side in one run), then the shipped model's evaluations; the dataset files
	@# each needs come from `make dataset` or the commands in docs/results.md, and a run whose
	@# files are absent is skipped with a note. bench/mocap.py needs BVH files and the
	@# diagnostics (python -m bench.diagnostics.NAME --help) inputs of one's own: run by hand
	@set -o pipefail; out=reports/bench; mkdir -p $$out; \
	run() { name=$$1; shift; echo "== python -m bench.$$*"; \
	  $(PY) -m bench."$$@" | tee $$out/$$name.txt || exit 1; echo "-> $$out/$$name.txt"; }; \
	have() { for f in "$$@"; do [ -f "$$f" ] && printf '%s ' "$$f"; done; true; }; \
	run generator generator; \
	run train train; \
	run predict predict; \
	run relational relational --repeats 5; \
	run scale scale; \
	run chains chains; \
	run synthetic synthetic --scenes 60; \
	files=$$(have data/fixed.h5 data/dynamic.h5 data/stiff.h5 data/fixed_tilted.h5 \
	  data/fixed_tilted_s1.h5 data/fixed_tilted_s2.h5 data/dynamic_tilted.h5 \
	  data/dynamic_waves_free.h5 data/spatial_fixed.h5 data/spatial_dynamic.h5 \
	  data/spatial_dynamic_waves.h5 data/spatial_fixed_tilted.h5 \
	  data/spatial_fixed_tilted_s3.h5 data/spatial_dynamic_tilted.h5); \
	if [ -n "$$files" ]; then run files files $$files --noise 0 0.01 0.03 --episodes 125; \
	else echo "== bench.files skipped: none of its data/*.h5 files (make dataset)"; fi; \
	for d in fixed dynamic spatial_fixed; do \
	  if [ -f data/$$d.h5 ]; then run views_$$d views --data data/$$d.h5 --episodes 125 \
	    --noise 0 0.01 0.03 --figure $$out/views_$$d.png; \
	  else echo "== bench.views on data/$$d.h5 skipped: no such file"; fi; \
	done; \
	run calibration calibration --figure $$out/reliability_relational.png; \
	run structureless structureless; \
	echo "make bench: every output above is in $$out/"

clean: ## remove the venv, caches, generated data and run outputs
	rm -rf $(VENV) data outputs multirun reports lightning_logs .pytest_cache .ruff_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
