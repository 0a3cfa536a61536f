# tdirb_ros developer entry points. `make demo` and `make test` do all set-up themselves.
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.tdirb-installed

# Loopback-only DDS for every process started from here: discovery stays on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export ROS_DOMAIN_ID ?= 42
unexport ROS_LOCALHOST_ONLY

# Run tests in a private network namespace that has only loopback, where the machine allows
# it (root or unprivileged user namespaces); otherwise the variables above confine DDS alone.
NETNS := $(shell if unshare -rn sh -c 'ip link set lo up' 2>/dev/null; then echo 'unshare -rn'; \
	elif unshare -n sh -c 'ip link set lo up' 2>/dev/null; then echo 'unshare -n'; fi)
ifneq ($(NETNS),)
ISOLATE = $(NETNS) sh -c 'ip link set lo up && exec "$$@"' isolate
endif

.PHONY: venv demo test bench plots clean

venv: $(STAMP)

$(STAMP): requirements.txt requirements-ros.txt requirements-dev.txt setup.py setup.cfg Makefile
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --disable-pip-version-check -q -r requirements-ros.txt \
		-r requirements.txt -r requirements-dev.txt
	$(PY) -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation -e .
	# setup.cfg puts the executables in lib/tdirb_ros (where `ros2 run` looks); link them
	# into the venv's bin for pip-world users.
	for exe in $(VENV)/lib/tdirb_ros/*; do ln -sf "../lib/tdirb_ros/$${exe##*/}" $(VENV)/bin/; done
	touch $(STAMP)

demo: venv
	$(ISOLATE) $(PY) -m tools.demo

test: venv
	$(ISOLATE) $(PY) -m pytest -q -p no:cacheprovider

bench: venv
	$(PY) -m tools.bench --output BENCHMARKS.md

# The README's pictures: a case (b) load case and the replayed misalignment sweep.
plots: venv
	rm -rf out/plots-replay
	$(VENV)/bin/tdirb plot --fx 1090e3 --fz 550e3 --tilt-x 0 --tilt-y 4e-3 -o docs/img
	# exit code 1 = some wrenches were not solved; they are part of what the plot shows
	-$(VENV)/bin/tdirb replay bags/paper_misalignment_sweep -o out/plots-replay
	$(VENV)/bin/tdirb plot --bag out/plots-replay -o docs/img

clean:
	rm -rf $(VENV) build install log *.egg-info
