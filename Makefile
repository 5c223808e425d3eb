# Two commands do all set-up on a fresh machine (Python 3.11, the package registries reachable):
#   make book   - build the whole book at the paper's full size (_build/html/index.html); executes only
#                 the chapters whose inputs changed, then writes the README's results table
#   make test   - run every test: unit tests, property tests at 200 examples per invariant, every
#                 notebook (papermill, FAST), the strict book build, every built page in Chromium,
#                 the README's numbers (make test-slow: the property tests alone at 1 000)
# Each creates the virtualenv .venv and installs the pinned requirements when needed (the first time
# about 1 GB from PyPI; the book's JavaScript comes from the npm registry). Both are quiet when all
# is well: a line per step, a line per chapter with its time; logs are shown only on failure.

# The interpreter the virtualenv is made from: Debian's /usr/bin/python3.11 when it can make one (its
# python3.11-venv is installed), else the first python3.11 on the PATH. Debian builds CPython with
# profile-guided and link-time optimisation; pyenv's default build (the PATH's python3.11 on the
# project's machines) has neither: the book's workloads need about 0.9 x its CPU time on Debian's,
# pure Python about 0.65 x, with the same numbers (benchmarks/bench_interpreter.py, side by side).
# An existing .venv is kept: remove it to make it again from another interpreter.
DEBIAN_PYTHON := /usr/bin/python3.11
ifeq ($(origin PYTHON),undefined)  # PYTHON=... on the command line or in the environment wins
PYTHON := $(shell $(DEBIAN_PYTHON) -c "import ensurepip, venv" >/dev/null 2>&1 && echo $(DEBIAN_PYTHON) || echo python3.11)
endif
# Every job here runs a process per core (chapters, pytest-xdist, Dask workers): one BLAS thread each,
# or their idle threads spin for a core (the same numbers; scripts/build_book.py sets it too).
export OPENBLAS_NUM_THREADS ?= 1
# The same numbers on every x86-64 machine: on a processor with AVX-512 NumPy dispatches some loops to
# AVX-512 versions (its X86_V4 group: power, exp, log, sorting, ...), whose last bits differ from its
# AVX2 versions, and the learners' long runs carry such a bit into other steps. The book's numbers are
# the AVX2 loops' (on an AVX-512 machine they are the same with X86_V4 off, every glued value); NumPy
# ignores the setting on a machine without AVX-512, where it is left empty. scripts/build_book.py sets
# it too, and the virtualenv's kernel has it in its kernel spec (KERNEL_ENV), so that a chapter run in a
# JupyterLab or a Voila started by hand gives the book's numbers as well.
X86_V4 := $(shell for f in avx512f avx512cd avx512bw avx512dq avx512vl; do grep -qsw $$f /proc/cpuinfo || exit 0; done; echo X86_V4)
ifeq ($(origin NPY_DISABLE_CPU_FEATURES),undefined)
NPY_DISABLE_CPU_FEATURES := $(X86_V4)
endif
export NPY_DISABLE_CPU_FEATURES
KERNEL_ENV := $(if $(X86_V4),--env NPY_DISABLE_CPU_FEATURES $(X86_V4))
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: bytecode test-bytecode context-stats book test test-slow unit notebooks book-fast pages benchmarks teach lab clean widget-js

$(STAMP): requirements.txt pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found (set PYTHON=...)"; exit 1; }
	@echo "setup: installing the pinned requirements into $(VENV) (PyPI; the first time about 1 GB, some minutes) ..."
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@log=$(VENV)/install.log; : > $$log; \
	{ $(PY) -m pip install --upgrade pip && \
	  $(PY) -m pip install -r requirements.txt && \
	  $(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3" $(KERNEL_ENV); } >> $$log 2>&1 \
	|| { tail -n 60 $$log; echo "setup: FAILED (the whole log: $$log)"; exit 1; }
	@touch $(STAMP)
	@echo "setup: done"

widget-js:
	@bash scripts/fetch_widget_js.sh

# The package's bytecode, written once before the many interpreters of a run import it (kernels,
# pytest-xdist and Dask workers, servers: about 90 in `make test`). Where PYTHONDONTWRITEBYTECODE is
# set (as on this project's machines) no interpreter writes it, so each would compile amd again (about
# 0.2 s of processor time each; compiling it all once takes about 0.4 s); pip does the same for what it
# installs. Python checks each .pyc against its source, so a stale one is never used.
bytecode: $(STAMP)
	@$(PY) -m compileall -q -j 0 amd scripts tests

# The same for pytest's own bytecode of the test modules, their asserts rewritten (scripts/rewrite_tests.py,
# checked against pytest's by tests/book/test_bytecode.py): each pytest process would otherwise rewrite
# all the test modules (some 80) when it collects, about 3 s of a core each, three processes at once at the start of
# `make test`; writing them once takes about 2.2 s of processor time, 1.0-1.4 s on 2 cores.
test-bytecode: $(STAMP)
	@$(PY) scripts/rewrite_tests.py tests

# BOOK_ARGS: e.g. --jobs 1 (one chapter at a time; default one per core) or --scheduler tcp://HOST:PORT
BOOK_ARGS ?=

book: $(STAMP) widget-js bytecode
	@$(PY) scripts/build_book.py --full $(BOOK_ARGS)
	@$(PY) scripts/readme_results.py --write
	@$(PY) -c "import webbrowser, pathlib; webbrowser.open(pathlib.Path('_build/html/index.html').resolve().as_uri())" >/dev/null 2>&1 || true

# One pytest run on every core (pytest-xdist; JOBS=auto: a process per core and one more, which runs
# while the browser tests wait, and a process per core for the built book's tests, which never wait;
# JOBS=2: two worker processes, JOBS=0: none): the unit
# tests, the property tests at 200 examples per invariant (HYPOTHESIS_PROFILE=test; =slow: 1 000) and
# every chapter executed once, FAST, by papermill (the long tests first, see tests/conftest.py); then
# the strict book build from those executed notebooks; then the tests that read the built book.
# The 200 are derandomised (the same every run) and, for the save/load invariant, cover every save
# point of every learner (tests/teaching/test_invariants.py); `make test-slow` runs the property
# tests alone at 1 000 examples per invariant (`make test HYPOTHESIS_PROFILE=slow`: all in one run at 1 000).
HYPOTHESIS_PROFILE ?= test
JOBS ?= auto
XDIST = -n $(JOBS) --dist loadgroup --no-loadscope-reorder
# The modules with tests that read the built book (marked built_book; tests/book/test_build_book.py checks
# the list): the second pytest run collects only these.
BOOK_TESTS = tests/book/test_pages.py tests/book/test_readme.py

test: $(STAMP) widget-js bytecode test-bytecode
	@echo "test: unit tests, property tests ($(HYPOTHESIS_PROFILE) profile), every chapter executed small (FAST) ..."
	@AMD_FAST=1 $(PY) -m pytest tests -m "not built_book" --hypothesis-profile=$(HYPOTHESIS_PROFILE) $(XDIST)
	@$(PY) scripts/build_book.py --fast
	@echo "test: every page of the FAST book in Chromium; the README's numbers ..."
	@$(PY) -m pytest $(BOOK_TESTS) -m built_book $(XDIST)

# The property tests alone at 1 000 examples per invariant (make test runs them at 200).
test-slow: $(STAMP) bytecode test-bytecode
	@echo "test-slow: the property tests at 1 000 examples per invariant ..."
	@AMD_FAST=1 $(PY) -m pytest tests -m slow --hypothesis-profile=slow $(XDIST)

unit: $(STAMP)
	$(PY) -m pytest tests -m "not notebook and not browser and not built_book and not server"

notebooks: $(STAMP)
	$(PY) -m pytest tests/book/test_notebooks.py

book-fast: $(STAMP) widget-js
	$(PY) scripts/build_book.py --fast

pages: $(STAMP)
	$(PY) -m pytest $(BOOK_TESTS) -m built_book

# Every benchmark prints its table; a missed target is reported at the end (machines are noisy).
benchmarks: $(STAMP)
	@failed=""; for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || failed="$$failed $$b"; done; \
	if [ -n "$$failed" ]; then echo "targets missed or errors in:$$failed"; exit 1; fi

# Regenerate data/context_stats.json (the context normalisation) after a change to the mouth or ear.
context-stats: $(STAMP)
	$(PY) scripts/make_context_stats.py

teach: $(STAMP)
	$(PY) -m amd teach --port 8866

# JupyterLab on 127.0.0.1 only, with its token (printed in the URL). Jupyter refuses to run as root
# unless told: as root (a container, CI) pass --allow-root.
lab: $(STAMP)
	@if [ "$$(id -u)" = 0 ]; then root=--allow-root; echo "lab: running as root, so with --allow-root"; else root=; fi; \
	$(VENV)/bin/jupyter lab --ip=127.0.0.1 $$root notebooks

clean:
	rm -rf _build artifacts
