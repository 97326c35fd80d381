# Two commands do all set-up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: demo test lint typecheck pytest clean urdf figures figures-peers suite

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-dev: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[dev,peers,cluster]'
	touch $@ $(VENV)/.installed

# The paper's comparison on the PA10 (Sec. 6): four controllers, figures, summary.
demo: $(VENV)/.installed
	$(BIN)/multipreview compare pa10-paper --out out/pa10-paper --workers 2

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check src tests benchmarks notebooks docs/readme_tables.py
	$(BIN)/ruff format --check src tests benchmarks notebooks docs/readme_tables.py

typecheck: $(VENV)/.installed-dev
	$(BIN)/mypy

pytest: $(VENV)/.installed-dev
	$(BIN)/pytest -q -n 2 --durations=20

test: lint typecheck pytest

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis

# Regenerate the shipped expanded URDFs from the xacro sources (tests check they match).
urdf: $(VENV)/.installed
	$(BIN)/multipreview urdf pa10 > urdf/pa10.urdf
	$(BIN)/multipreview urdf planar4 > urdf/planar4.urdf

# The README's figures and tables (docs/), from the commands that make them.
figures: $(VENV)/.installed
	$(BIN)/multipreview compare pa10-paper --out docs/pa10-paper --quiet
	$(BIN)/multipreview compare planar4 --out docs/planar4 --quiet --no-maps
	$(BIN)/multipreview map pa10-paper --t 0,9 --out docs/maps
	$(BIN)/multipreview view docs/pa10-paper/runs/MultiPreview.npz --html docs/pa10-paper/replay.html --screenshot docs/pa10-paper/replay.png

# The README's "Against pink and mink": ours and the peers on three scenarios (docs/peers/).
PEER_RUN = compare --controllers NoPreview,SinglePreview,MultiPreview,GlobalReference,PinkBarrier,MinkAvoid --no-maps --quiet
figures-peers: $(VENV)/.installed-dev
	$(BIN)/multipreview $(PEER_RUN) pa10-paper --out out/peers/pa10-paper
	$(BIN)/multipreview $(PEER_RUN) planar4 --out out/peers/planar4
	$(BIN)/multipreview $(PEER_RUN) docs/peers/pa10-box.toml --out out/peers/pa10-box
	$(BIN)/python -m multipreview.peers.figure docs/peers/peers.png out/peers/pa10-paper out/peers/planar4 out/peers/pa10-box=docs/peers/pa10-box_scene.toml
	for s in pa10-paper planar4 pa10-box; do cp out/peers/$$s/summary.md docs/peers/$$s.md; cp out/peers/$$s/summary.json docs/peers/$$s.json; done

# The shipped scenario suite (suites/): generate the scenes if missing (fixed seeds), label
# the unlabelled ones with the global reference, sweep every controller (peers included) on
# the designed scenes and on the generated ones labelled feasible, on a local pool
# (resumable: run it again after an interruption), and write out/suite/report.md.
SUITE_ROBOTS ?= pa10 planar4 panda
SUITE_N ?= 45
SUITE_OUT ?= out/suite
SUITE_CONTROLLERS ?= NoPreview,SinglePreview,MultiPreview,GlobalReference,PinkBarrier,MinkAvoid
SUITE_LABELS ?= feasible
SUITE_SCENES = $(addprefix suites/generated/,$(SUITE_ROBOTS)) suites/designed/list.txt
suite: $(VENV)/.installed-dev
	for r in $(SUITE_ROBOTS); do test -f suites/generated/$$r/generation.json || \
		$(BIN)/multipreview suite generate --robot $$r --n $(SUITE_N) --seed 0 \
		--out suites/generated/$$r || exit 1; done
	$(BIN)/multipreview suite label $(SUITE_SCENES) --timeout 300
	$(BIN)/multipreview sweep suites/designed/list.txt --controllers $(SUITE_CONTROLLERS) \
		--seeds 0 --out $(SUITE_OUT)
	$(BIN)/multipreview sweep suites/generated/interleaved.txt --labels $(SUITE_LABELS) \
		--controllers $(SUITE_CONTROLLERS) --seeds 0 --out $(SUITE_OUT)
	$(BIN)/multipreview report $(SUITE_OUT)
