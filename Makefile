# The two set-up commands of the README. Both create .venv, install palmgrasp with the
# CPU torch pin from constraints.txt, then run the main job (demo) or the test suite (test).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test install corpus training-data clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/palmgrasp demo --out demo_out

test: $(STAMP)
	$(BIN)/python -m pytest -q

# The training corpus (not in git): 300 seen objects x (32 force-closure + 32 heuristic)
# labelled grasps, in runs/corpus/. Resumable: run it again to continue.
CORPUS_ARGS := --split seen --objects 300 --grasps-per-object 32 --candidates 64
corpus: $(STAMP)
	$(BIN)/palmgrasp dataset build --generator heuristic $(CORPUS_ARGS) --out runs/corpus/heuristic
	$(BIN)/palmgrasp dataset build --generator force-closure $(CORPUS_ARGS) --out runs/corpus/force-closure

# The diffusion models' training data (not in git): force-closure grasps on every seen object
# outside the frozen holdout (object_models/holdout.py), household sources (procedural, ycb)
# at 32 grasps per object and random_urdfs shapes at 12, so neither dominates. Resumable.
TRAINING_ARGS := --generator force-closure --split seen --training-pool --candidates 64
training-data: $(STAMP)
	$(BIN)/palmgrasp dataset build $(TRAINING_ARGS) --sources procedural ycb --grasps-per-object 32 \
		--out runs/training/household
	$(BIN)/palmgrasp dataset build $(TRAINING_ARGS) --sources random_urdfs --grasps-per-object 12 \
		--out runs/training/shapes

clean:
	rm -rf $(VENV) demo_out
