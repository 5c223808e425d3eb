# Two commands do all set-up on a fresh machine (Python 3.11):
#   make book   - build the whole book at the paper's full size (opens _build/html/index.html)
#   make test   - run every test: unit tests, property tests at 1 000 examples, notebooks (papermill +
#                 nbval, FAST), strict book build
# Each creates the virtualenv .venv and installs the pinned requirements when needed.

PYTHON ?= python3.11
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: context-stats book test unit notebooks nbval book-fast benchmarks teach lab clean widget-js

$(STAMP): requirements.txt pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found (set PYTHON=...)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3" >/dev/null
	touch $(STAMP)

widget-js:
	if [ -f scripts/fetch_widget_js.sh ]; then bash scripts/fetch_widget_js.sh; fi

book: $(STAMP) widget-js
	$(PY) scripts/build_book.py --full
	@echo "Book built: open file://$(CURDIR)/_build/html/index.html"
	@$(PY) -c "import webbrowser, pathlib; webbrowser.open(pathlib.Path('_build/html/index.html').resolve().as_uri())" >/dev/null 2>&1 || true

test: $(STAMP) widget-js
	AMD_FAST=1 $(PY) -m pytest tests
	$(PY) -m pytest -m slow --hypothesis-profile=slow -p no:cacheprovider tests
	AMD_FAST=1 $(PY) -m pytest --nbval-lax --nbval-current-env -p no:cacheprovider artifacts/executed
	$(PY) scripts/build_book.py --fast

# Every benchmark prints its table; a missed target is reported at the end (machines are noisy).
benchmarks: $(STAMP)
	@failed=""; for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || failed="$$failed $$b"; done; \
	if [ -n "$$failed" ]; then echo "targets missed or errors in:$$failed"; exit 1; fi

# Regenerate data/context_stats.json (the context normalisation) after a change to the mouth or ear.
context-stats: $(STAMP)
	$(PY) scripts/make_context_stats.py

teach: $(STAMP)
	$(PY) -m amd teach --port 8866

lab: $(STAMP)
	$(VENV)/bin/jupyter lab --ip=127.0.0.1 notebooks

clean:
	rm -rf _build artifacts
