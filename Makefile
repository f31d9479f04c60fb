PYTHON ?= python3
PYTEST  = $(PYTHON) -m pytest
JOBS   ?= 2

.PHONY: install test test-slow test-sanitize test-all bench paper docs tutorial-figures clean

install:  ## install elgen and its dependencies (incl. dev extras) into the active Python environment
	$(PYTHON) -m pip install --upgrade pip
	$(PYTHON) -m pip install -e ".[dev]"
	$(PYTHON) -m compileall -q elgen   # bytecode for the editable install: pip compiles only what it copies

test:  ## the default test suite (under ~10 min on 2 cores)
	$(PYTEST) -q -n $(JOBS) -m "not slow"

test-sanitize:  ## driver + generated code of every controller/trigger under ASan+UBSan, C-level tests (about a minute)
	ELGEN_SANITIZE=1 $(PYTEST) -q -n $(JOBS) tests/test_sanitize.py

test-slow:  ## long-running tests only
	$(PYTEST) -q -n $(JOBS) -m slow

bench:  ## speed of the compiled simulator (DESIGN.md §3): table + bench_out/bench.json; not part of make test
	OPENBLAS_NUM_THREADS=1 $(PYTHON) -m elgen.bench --out bench_out   # idle BLAS threads spin on 2 cores

paper:  ## reproduce the paper: paper_report/ (report.md, report.json, figures/, runs/); about half a minute
	$(PYTHON) -m elgen paper --out paper_report

docs:  ## the documentation site (mkdocs.yml): --strict, so a broken link or reference fails the build; into site/
	NO_MKDOCS_2_WARNING=1 $(PYTHON) -m mkdocs build --strict
	@echo "docs: built with --strict, 0 warnings (any warning aborts the build)"

test-all:
	$(PYTEST) -q -n $(JOBS)

clean:
	rm -rf build dist *.egg-info .pytest_cache site
	find codegen_out -mindepth 1 ! -name README.md -exec rm -rf {} +

tutorial-figures:  ## run docs/tutorial.md as the tests do and copy the figures it draws into docs/tutorial/figures/
	$(PYTHON) tests/docs_pages.py docs/tutorial.md --figures
