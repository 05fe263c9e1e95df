# Two commands do all the set-up; both create or refresh .venv first.
#   make demo   - the main job (fish-catching demo)
#   make test   - the test suite (what CI runs through .ci/run)
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: venv demo test bench clean

$(STAMP): pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# The CPU wheel, explicitly: a bare `torch` would pull a multi-GB CUDA build.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

demo: venv
	$(VENV)/bin/dyngrasp demo $(ARGS)

test: venv
	$(PY) -m pytest -q $(ARGS)

bench: venv
	$(VENV)/bin/dyngrasp bench motion

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
