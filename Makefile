# Two commands: `make demo` runs the default scenario, `make test` runs the test suite.
# Both create .venv and install the pinned dependencies on first use.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PACKAGES := src/swarm_msgs_py src/swarm_world src/swarm_robot
PACKAGE_FILES := $(shell find $(PACKAGES) -name setup.py -o -name package.xml)

.PHONY: demo test lint bench clean-runs help

help:
	@echo "make demo   run the default scenario (flat wall) with 30 robots and leave a run folder"
	@echo "make test   run the test suite"
	@echo "make lint   ruff over the whole tree"

$(STAMP): requirements.txt $(PACKAGE_FILES)
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps $(addprefix -e ,$(PACKAGES))
	@touch $(STAMP)

demo: $(STAMP)
	$(PY) scripts/swarm run --robots 30

test: $(STAMP)
	$(PY) -m pytest

lint: $(STAMP)
	$(PY) -m ruff check .

clean-runs:
	rm -rf ros2_ws/runs
