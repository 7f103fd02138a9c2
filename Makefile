# Two commands do all set-up on a fresh machine: `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test install install-test install-docs docs bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

install: $(BIN)/python
	$(BIN)/pip install -q -e ".[all]"
	$(MAKE) -s -C controller || echo "controller/ not built (no C compiler?): the simulator runs the Python controller"

install-test: $(BIN)/python
	$(BIN)/pip install -q -e ".[test]"
	$(MAKE) -s -C controller
	bash .ci/install-browser

demo: install
	$(BIN)/decoupled-rrr reproduce --output out

# The suite on two processes (pytest-xdist), then the tests that bound a wall time, alone.
test: install-test
	$(BIN)/python -m pytest -n 2 --dist loadgroup -m "not serial" --durations=20
	$(BIN)/python -m pytest -m serial

install-docs: $(BIN)/python
	$(BIN)/pip install -q -e ".[docs]"

# The documentation site, offline, into docs/_build/html; strict as in tests/test_docs_site.py.
docs: install-docs
	$(BIN)/python -m sphinx -b html -W --keep-going -j auto -n docs docs/_build/html

bench: install-test
	$(BIN)/python benchmarks/run.py

clean:
	$(MAKE) -s -C controller clean
	rm -rf $(VENV) out docs/_build docs/api/generated docs/gallery docs/notebooks
