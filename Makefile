# Everything from nothing: `make test` and `make book` create the virtual
# environment and install the pinned dependencies on first use.
SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml constraints.txt | cksum | cut -d' ' -f1)
export MUJOCO_GL ?= egl
export OMP_NUM_THREADS ?= 1
# The demonstrators' plans, kept once for every process of a run (goalmap.core.fit_cache.PLAN_CACHE_ENV)
export GOALMAP_PLAN_CACHE ?= $(CURDIR)/_build/plan-cache

.PHONY: setup test test-fast book notebooks lab browser browse bench language-rates clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[test,book,cluster,language]'
	rm -f $(VENV)/.installed-*
	touch $@

# jupytext text notebooks are the source; the .ipynb pairs are generated for nbval.
notebooks: $(STAMP)
	$(BIN)/jupytext --quiet --to ipynb notebooks/*.md

# The whole suite: unit tests, slow learning tests, and every notebook run by nbval
# on the quick profile, one worker process per core (the cells of a notebook stay on one worker, in order).
# GOALMAP_JOBS=1: a chapter's sweep runs in its own process, since pytest's workers already fill the cores.
test: notebooks browser
	GOALMAP_PROFILE=quick GOALMAP_JOBS=$${GOALMAP_JOBS:-1} $(BIN)/python -m pytest $(HEAVY_FIRST) notebooks/*.ipynb tests --nbval-lax \
		-p no:cacheprovider -n auto --dist loadgroup --no-loadscope-reorder --durations=40

# The longest chapters first (each runs whole on one worker), so that the short tests fill the cores at the end
# instead of one long chapter running alone (pytest collects a path given twice once; xdist keeps this order).
HEAVY_FIRST := $(addprefix notebooks/,10_language.ipynb 06_data_efficiency.ipynb 01_environments.ipynb 11_maze.ipynb \
	07_instruction_swap.ipynb 04_following_instructions.ipynb 09_noise_ablation.ipynb 08_action_swap.ipynb)

# Unit tests only, without slow learning runs or notebooks.
test-fast: $(STAMP)
	$(BIN)/python -m pytest tests -m "not slow" -p no:cacheprovider

# Build the book, executing every notebook (profile from GOALMAP_PROFILE, default full): first the
# chapters not yet executed for these inputs, one per core (book/_ext/executed.py; each chapter's sweeps in
# its own process, GOALMAP_JOBS=1), then the build.
book: $(STAMP)
	mkdir -p _build && GOALMAP_JOBS=$${GOALMAP_JOBS:-1} $(BIN)/python book/_ext/executed.py 2>&1 | tee _build/execute.log
	$(BIN)/jupyter-book build . -W --keep-going 2>&1 | tee _build/book.log
	@echo "HTML in _build/html/index.html"

# JupyterLab with jupytext: every chapter (notebooks/*.md) opens as a notebook ("Open With > Notebook"),
# paired with its .ipynb (notebooks/jupytext.toml): saving writes the text back to the .md, which stays the
# source, and the outputs to the .ipynb. The [lab] extra is installed once (its own stamp); as root (a
# container) Jupyter needs --allow-root. LAB_ARGS adds options (e.g. --no-browser --port=8899), LAB_DIR
# another folder to serve.
LAB_STAMP := $(VENV)/.lab-$(shell cat pyproject.toml constraints.txt | cksum | cut -d' ' -f1)
LAB_DIR ?= notebooks
LAB_ARGS ?=
lab: $(LAB_STAMP)
	$(BIN)/jupyter-lab $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS) $(LAB_DIR)

$(LAB_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[lab]'
	rm -f $(VENV)/.lab-*
	touch $@

# Debian's Chromium for the browser check of the book (Playwright drives it; its own browser download
# is not used). Installed once, when missing.
browser: $(STAMP)
	@command -v chromium >/dev/null || command -v chromium-browser >/dev/null || \
		(apt-get update -qq && apt-get install -y -qq chromium >/dev/null)

# Read the built book in Chromium at 1280 and 390 px (screenshots in _build/screenshots).
browse: browser
	$(BIN)/python .ci/browse_book.py _build/html

bench: $(STAMP)
	for b in benchmarks/*.py; do $(BIN)/python $$b; done

# Chapter 10's measurements of sentences alone (every task, 5 seeds of sentences; no training): the
# encoders' reading rates (results/language-reading.json) and the refusal and relational rates
# (results/language-understanding.json). Chapter 10 reads them instead of encoding every sentence again.
# From a clean commit, as every committed result.
language-rates: $(STAMP)
	$(BIN)/python -c "from goalmap.experiments.catalog.language import write_reading_rates as w; print(w('results'))"
	$(BIN)/python -c "from goalmap.experiments.catalog.understanding import write_rates as w; print(w('results'))"

clean:
	rm -rf _build notebooks/*.ipynb .jupyter_cache
