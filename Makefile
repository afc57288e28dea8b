# The two set-up commands of the README. Both create .venv, install palmgrasp with the
# CPU torch pin from constraints.txt, then run the main job (demo) or the test suite (test).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test install training-data training-views tactile-corpus clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	@echo "installing palmgrasp and its dependencies into $(VENV) (about 4 minutes on a fresh machine) ..."
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/palmgrasp demo --out demo_out

# The tests on every core (at most 4 processes, a test file to one), then the real-time ones alone.
test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --maxprocesses 4 --dist loadfile -m "not realtime"
	$(BIN)/python -m pytest -q -m realtime

# The diffusion models' training data (not in git): force-closure grasps on the seen objects
# outside the frozen holdout (object_models/holdout.py). Every household object (procedural,
# ycb: 162) at 32 of 64 candidates; 300 of the 499 random_urdfs shapes at 8 of 32 (on
# 2 cores: about 80 + 35 min). Resumable.
TRAINING_ARGS := --generator force-closure --split seen --training-pool
training-data: $(STAMP)
	$(BIN)/palmgrasp dataset build $(TRAINING_ARGS) --sources procedural ycb --grasps-per-object 32 \
		--candidates 64 --out runs/training/household
	$(BIN)/palmgrasp dataset build $(TRAINING_ARGS) --sources random_urdfs --objects 300 --grasps-per-object 8 \
		--candidates 32 --out runs/training/shapes

# What a camera above a table sees of every training-pool object (not in git): 4 views each, for
# training the diffusion models on views (learned/training/diffusion.py, view_corpus). About 15 min
# on 2 cores. Resumable.
training-views: $(STAMP)
	$(BIN)/palmgrasp dataset views --views 4 --out runs/training/views

# The tactile corpus of the refiner and the tactile encoders (not in git): palm-diffusion's
# samples (all of them, not its top-ranked) on 400 training-pool objects, 48 each, 4 of which
# are also run after a joints and a pose perturbation; and 100 unseen objects at 16 each,
# for the encoder benchmark only (never for training or selection). Resumable.
tactile-corpus: $(STAMP)
	$(BIN)/palmgrasp dataset build --generator palm-diffusion --split unseen --objects 100 \
		--grasps-per-object 16 --out runs/tactile/unseen
	$(BIN)/palmgrasp dataset build --generator palm-diffusion --split seen --training-pool --objects 400 \
		--grasps-per-object 48 --perturbed-grasps 4 --out runs/tactile/seen

clean:
	rm -rf $(VENV) demo_out
