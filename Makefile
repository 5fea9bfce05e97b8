# Two entry points do all set-up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test test-slow bench install lab docs clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

$(VENV)/.installed-%: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,$*]'
	touch $@

# JupyterLab on the labs folder (a browser tab opens; stop it with Ctrl-C). In a container
# running as root, Jupyter needs --allow-root.
lab: $(VENV)/.installed-lab
	$(VENV)/bin/jupyter lab $(LAB_ARGS) $$([ "$$(id -u)" = 0 ] && echo --allow-root) labs

# The documentation site in docs/_build/html: docs/ and every lab master executed; a broken
# cross-reference or a cell that raises fails the build.
docs: $(VENV)/.installed-docs
	MPLBACKEND=Agg $(PY) -m sphinx -n -W --keep-going -q -b html -c docs . docs/_build/html

demo: $(STAMP)
	MPLBACKEND=Agg $(PY) -m ecool demo --out out
	MPLBACKEND=Agg $(PY) -m assessment report assessment/data/sample_survey.csv \
		--items assessment/data/sample_items.csv --out out/assessment
	MPLBACKEND=Agg $(PY) -m assessment check assessment/data/table_3_2.csv
	for lab in labs/*/; do \
		name=$$(basename $$lab); \
		MPLBACKEND=Agg $(PY) -m grader grade $$lab $$lab/submissions --out out/grades/$$name || exit 1; \
		cat out/grades/$$name/gradebook.csv; \
	done
	MPLBACKEND=Agg $(PY) -m assessment report assessment/data/sample_survey.csv \
		--items assessment/data/sample_items.csv --outcomes assessment/data/sample_outcomes.csv \
		--gradebook out/grades/*/gradebook.csv --out out/assessment-abet

# Two workers (pytest-xdist): the suite is about 4.5 minutes on two cores instead of 7.5.
# TEST_WORKERS=0 runs it in one process.
TEST_WORKERS ?= 2
test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -n $(TEST_WORKERS)

# The checks marked slow (deselected by `make test`); CI runs them when its time allows.
# pytest's exit 5 (nothing marked slow yet) is not a failure.
test-slow: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -m slow || [ $$? -eq 5 ]

bench: $(STAMP)
	MPLBACKEND=Agg $(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) out .pytest_cache docs/_build docs/_generated docs/_api
