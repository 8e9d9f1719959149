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

# tf2_msgs (src/tf2_msgs) is built from the rosidl wheels unless a sourced ROS has its own;
# the wheels' CMake packages live under the virtualenv, which is then a CMake prefix.
ifeq ($(shell scripts/ros_has_package tf2_msgs && echo yes),yes)
COLCON_ARGS := --packages-skip tf2_msgs
BUILD_TOOLS := true
else
COLCON_ARGS :=
BUILD_TOOLS := scripts/build_tools $(VENV)/bin/python
endif
COLCON_ENV := CMAKE_PREFIX_PATH=$(CURDIR)/$(VENV)$${CMAKE_PREFIX_PATH:+:$$CMAKE_PREFIX_PATH} \
  AMENT_PREFIX_PATH=$(CURDIR)/$(VENV)$${AMENT_PREFIX_PATH:+:$$AMENT_PREFIX_PATH}

# A failed build is run again with its output shown; an interrupted one (colcon exits 2 on
# Ctrl-C) is not.
build: install
	@$(BUILD_TOOLS)
	cd ros2_ws && $(COLCON_ENV) ../$(ROSENV) colcon --log-level error build $(COLCON_ARGS) --event-handlers console_cohesion- summary+ >/dev/null \
	  || { status=$$?; [ $$status -ne 2 ] || exit 130; $(COLCON_ENV) ../$(ROSENV) colcon build $(COLCON_ARGS) --event-handlers console_direct+; exit 1; }

test: build
	$(ROSENV) python -m pytest $(PYTEST_ARGS)

demo: build
	$(ROSENV) myrmex_launch demo

bench: build
	@export MYRMEX_FIGURES=$$(mktemp); \
	for b in bench/bench_*.py; do echo "== $$b"; $(ROSENV) python $$b || { rm -f $$MYRMEX_FIGURES; exit 1; }; done; \
	$(ROSENV) python bench/figures.py $$MYRMEX_FIGURES; rm -f $$MYRMEX_FIGURES

# EXPERIMENT=<name> (an experiment of 'experiments --list'; default all). The simulator's
# scenarios are another vocabulary (myrmex_launch --list-scenarios), hence no SCENARIO=.
experiments: build
	@test -z "$(SCENARIO)" || { echo "make experiments takes EXPERIMENT=<name> (experiments --list), not SCENARIO="; exit 2; }
	$(ROSENV) experiments $(or $(EXPERIMENT),all)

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
