# Myrmex: two commands do everything on a fresh machine with CPython 3.11 and no ROS.
#   make demo   install, build, run the main job on the simulator
#   make test   install, build, run every test
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
STAMP := $(VENV)/.installed
ROSENV := scripts/rosenv
PYTEST_ARGS ?=

.PHONY: all install build test demo bench experiments lint typecheck urdf clean distclean

all: build

$(STAMP): requirements.txt
	@$(PYTHON) -c 'import sys; assert sys.version_info[:2] == (3, 11), "Myrmex needs CPython 3.11 (the ROS 2 Jazzy and pybullet wheels); got " + sys.version' 
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --disable-pip-version-check -q -r requirements.txt
	@touch $(STAMP)

install: $(STAMP)

build: install
	cd ros2_ws && ../$(ROSENV) colcon --log-level error build --event-handlers console_cohesion- summary+ >/dev/null \
	  || (cd ros2_ws && ../$(ROSENV) colcon build --event-handlers console_direct+; exit 1)

test: build
	$(ROSENV) python -m pytest $(PYTEST_ARGS)

demo: build
	$(ROSENV) myrmex_launch demo

bench: build
	@export MYRMEX_FIGURES=$$(mktemp); \
	for b in bench/bench_*.py; do echo "== $$b"; $(ROSENV) python $$b || { rm -f $$MYRMEX_FIGURES; exit 1; }; done; \
	$(ROSENV) python bench/figures.py $$MYRMEX_FIGURES; rm -f $$MYRMEX_FIGURES

experiments: build
	$(ROSENV) experiments $(or $(SCENARIO),all)

lint: install
	$(ROSENV) ruff check src tests bench

typecheck: install
	$(ROSENV) mypy

urdf: build
	$(ROSENV) generate_urdf

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log

distclean: clean
	rm -rf $(VENV)
