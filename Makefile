# Two set-up commands: `make run` and `make test`. Each creates .venv if missing and installs what it needs.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.alan-installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: install run test lint bench science

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# The CPU wheel first, so that the project's torch range is already satisfied.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

run: install
	$(VENV)/bin/alan serve

test: install
	$(VENV)/bin/pytest -q

science: install
	$(VENV)/bin/pytest -q -m science

lint: install
	$(VENV)/bin/ruff check core server storage benchmarks tests
	$(VENV)/bin/mypy

bench: install
	$(VENV)/bin/alan bench --json
