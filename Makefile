# One-command set-up and jobs. `make demo` runs the paper scenario end to end (recorded and analysed);
# `make test` runs every test. Both create or reuse the venv in .venv and build ros2_ws first.
# Idempotent: with nothing changed, the set-up steps are up to date and the job starts at once.

PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
WS := ros2_ws
VENV_STAMP := $(VENV)/.uvms-installed
BUILD_STAMP := $(WS)/install/.uvms-built
ROS2_SHIM := $(VENV)/bin/ros2
WS_SOURCES := $(shell find $(WS)/src vendor -type f -not -name '*.pyc' -not -path '*/__pycache__/*' 2>/dev/null)
ENV := tools/with_env
SCENARIO ?= paper
CAMPAIGN ?= campaigns/envelope.yaml
CAMPAIGN_OUT ?= bags/campaigns/$(basename $(notdir $(CAMPAIGN)))
CAMPAIGN_ARGS ?=
PYTEST_ARGS ?=

.PHONY: all venv build demo test bench campaign clean help
all: build

help:
	@echo "make demo   - run the paper scenario as a node graph, record it to bags/, analyse the bag"
	@echo "make test   - run all tests (unit, headless closed loop, node-graph integration)"
	@echo "make bench  - run the model and controller benchmarks, write bench/results.json"
	@echo "make campaign - run (or resume) CAMPAIGN=$(CAMPAIGN) into $(CAMPAIGN_OUT) on all cores, then report"
	@echo "make build  - set up .venv (pinned requirements.txt, and the venv-only ros2 stand-in) and colcon-build ros2_ws"
	@echo "make clean  - remove .venv and the colcon build/install/log trees"
	@echo "variables: PYTHON=$(PYTHON) SCENARIO=$(SCENARIO) PYTEST_ARGS='$(PYTEST_ARGS)' CAMPAIGN_ARGS='$(CAMPAIGN_ARGS)'"

venv: $(VENV_STAMP) $(ROS2_SHIM)
$(VENV_STAMP): requirements.txt tools/fix_ros_wheel_cmake.py
	@$(PYTHON) -c 'import sys; v = sys.version_info[:2]; sys.exit(0 if (3, 10) <= v <= (3, 13) else "ROS 2 Jazzy wheels need CPython 3.10-3.13, $(PYTHON) is %d.%d; set PYTHON=python3.X" % v)'
	@test -x $(VPY) || { echo "[setup] creating $(VENV) with $(PYTHON)"; $(PYTHON) -m venv $(VENV); }
	@echo "[setup] installing pinned requirements into $(VENV) (first time: about a minute)"
	@$(VPY) -m pip install --disable-pip-version-check -r requirements.txt > $(VENV)/pip-install.log 2>&1 \
	    || { tail -n 30 $(VENV)/pip-install.log; echo "[setup] pip install failed, full log: $(VENV)/pip-install.log"; exit 1; }
	@$(VPY) tools/fix_ros_wheel_cmake.py
	@touch $@

# `ros2` INTO THE VENV ONLY: tools/ros2_shim.py (run, pkg executables, topic list/echo/hz), so the README's
# commands are the same here and on a full ROS 2 install, where the real ros2cli is used and this is absent.
$(ROS2_SHIM): $(VENV_STAMP)
	@printf '#!/bin/sh\n# the venv stand-in for ros2cli, written by make venv (see tools/ros2_shim.py)\nexec "$$(dirname "$$0")/python" "%s" "$$@"\n' "$(abspath tools/ros2_shim.py)" > $@
	@chmod +x $@

build: $(BUILD_STAMP)
$(BUILD_STAMP): $(VENV_STAMP) $(ROS2_SHIM) $(WS_SOURCES)
	@echo "[setup] colcon build of $(WS) (log in $(WS)/log)"
	@# vendor/tf2_msgs only where the environment has no tf2_msgs of its own (docs/ros2.md "Vendored tf2_msgs"):
	@# on a full ROS 2 install the real package is found and nothing is shadowed
	@cd $(WS) && if ../$(ENV) --no-workspace python -c 'import sys; from ament_index_python.packages import get_package_prefix as p; sys.exit(p("tf2_msgs").startswith(sys.argv[1]))' $(abspath $(WS))/install/ 2>/dev/null; \
	    then bases="src"; else bases="src ../vendor"; fi; \
	    ../$(ENV) --no-workspace colcon build --base-paths $$bases --event-handlers console_cohesion- console_stderr- summary+ \
	    --cmake-args -DPython3_EXECUTABLE=$(abspath $(VPY)) -DBUILD_TESTING=OFF
	@touch $@

demo: $(BUILD_STAMP)
	@tools/ros2run uvms_bringup run_graph --scenario $(SCENARIO) --analyze

test: $(BUILD_STAMP)
	@$(ENV) python -m pytest $(PYTEST_ARGS)

campaign: $(BUILD_STAMP)
	@tools/ros2run uvms_campaign campaign run $(CAMPAIGN) --out $(CAMPAIGN_OUT) $(CAMPAIGN_ARGS)

bench: $(BUILD_STAMP)
	@$(ENV) python bench/run_all.py

clean:
	rm -rf $(VENV) $(WS)/build $(WS)/install $(WS)/log
