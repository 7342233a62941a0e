# Two entry points, each sets up its own virtual environment in .venv:
#   make reproduce   the paper reproduction (Tables 1-2, Figures 4-7) into outputs/
#   make test        the test suite
# The constraints file pins the CPU build of torch so set-up never pulls a CUDA build. pip takes
# that build from its configured indexes when it has it, else from PyTorch's CPU index.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip install --quiet --disable-pip-version-check -c constraints.txt
TORCH_INDEX ?= https://download.pytorch.org/whl/cpu

.PHONY: reproduce test lint clean-venv

$(VENV)/.installed: pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) "torch==2.13.0+cpu" 2>/dev/null || $(PIP) --extra-index-url $(TORCH_INDEX) "torch==2.13.0+cpu"
	$(PIP) -e ".[dev]"
	touch $@

reproduce: $(VENV)/.installed
	$(PY) experiments/reproduce.py $(ARGS)

test: $(VENV)/.installed
	$(PY) -m ruff check neurosmc experiments tests
	$(PY) -m pytest $(ARGS)

clean-venv:
	rm -rf $(VENV)
