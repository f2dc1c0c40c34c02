# Two set-up commands: `make run` and `make test`. Each creates .venv if missing and installs what it needs.
VENV ?= .venv
LEROBOT_VENV ?= .venv-lerobot
PY := $(VENV)/bin/python
STAMP := $(VENV)/.alan-installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: install run test lint bench science lerobot-venv

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# The CPU wheel first, so that the project's torch range is already satisfied.
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[test,ray]'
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

# The validator venv: lerobot 0.4.4 (Python 3.11, its own torch) reads what `alan export lerobot` writes.
# The tests use it when it exists (tests/export); .ci/run builds it so that CI never skips them.
$(LEROBOT_VENV)/.lerobot-installed: tests/export/validator-requirements.txt
	test -x $(LEROBOT_VENV)/bin/python || python3.11 -m venv $(LEROBOT_VENV)
	$(LEROBOT_VENV)/bin/python -m pip install -q --upgrade pip
	$(LEROBOT_VENV)/bin/python -m pip install -q -r tests/export/validator-requirements.txt
	$(LEROBOT_VENV)/bin/python -m pip install -q --no-deps lerobot==0.4.4
	$(LEROBOT_VENV)/bin/python -c "import lerobot.datasets.lerobot_dataset"
	touch $@

lerobot-venv: $(LEROBOT_VENV)/.lerobot-installed
