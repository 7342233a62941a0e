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

.PHONY: reproduce test test-fast docs lint clean-venv clean-cache

$(VENV)/.installed: pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) "torch==2.13.0+cpu" 2>/dev/null || $(PIP) --extra-index-url $(TORCH_INDEX) "torch==2.13.0+cpu"
	$(PIP) -e ".[dev,docs]"
	touch $@

reproduce: $(VENV)/.installed
	$(PY) experiments/reproduce.py $(ARGS)

# the tests run in parallel (pytest-xdist, JOBS workers: one per core; the tests of one xdist_group, the
# SLURM tests with their one cluster, on one worker); the fused-against-eager and
# lowering tests marked `every_isa` (the paper's loop with learning and per-seed perturbations,
# the generated sin/cos in float64 and float32, every lowered operation and torch.nn layer, forward and VJP) then run
# again at every narrower SIMD instruction set this CPU has (an AVX-512 machine also proves the AVX2
# and scalar kernels), each with a kernel cache of its own. With ARGS (a file, -k ...) only those
# tests run, at the machine's own instruction set.
JOBS ?= auto
OTHER_ISAS = $(shell $(PY) -c "from neurosmc.codegen.torch_api import instruction_sets; print(*instruction_sets()[1:])")

test: $(VENV)/.installed
	$(PY) -m ruff check neurosmc experiments benchmarks docs_tools tests hydra_plugins
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --quiet --site-dir "$${TMPDIR:-/tmp}/neurosmc-site-$$(id -u)"
	$(PY) -m pytest -n $(JOBS) --dist loadgroup $(ARGS)
	@if [ -z "$(ARGS)" ]; then for isa in $(OTHER_ISAS); do \
		echo "fused-against-eager tests at ATEN_CPU_CAPABILITY=$$isa"; \
		ATEN_CPU_CAPABILITY=$$isa NEUROSMC_CACHE_DIR="$${TMPDIR:-/tmp}/neurosmc-test-$$isa-$$(id -u)" \
			$(PY) -m pytest -n $(JOBS) -m every_isa -q || exit 1; \
	done; fi

# the documentation site into site/ (mkdocs.yml; warnings are errors): open site/index.html, or
# .venv/bin/mkdocs serve for a live preview
docs: $(VENV)/.installed
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict

# the edit-test loop: the suite without the tests marked slow (processes end to end, long runs), at this
# CPU's own instruction set; make test stays the full suite (and CI's)
test-fast: $(VENV)/.installed
	$(PY) -m pytest -n $(JOBS) -m "not slow" $(ARGS)

clean-venv:
	rm -rf $(VENV)

# the built kernels (NEUROSMC_CACHE_DIR, else ~/.cache/neurosmc): built again when next needed
clean-cache: $(VENV)/.installed
	rm -rf "$$($(PY) -c 'from neurosmc.codegen.torch_api import cache_dir; print(cache_dir())')"
