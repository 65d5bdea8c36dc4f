# Two commands on a fresh clone: `make demo` (the main job) and `make test`.
# Both create .venv when missing and install the package with its extras; later runs reuse it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: demo test test-noble test-slow bench params lint venv clean

# The Ubuntu 24.04 (Noble) platform of ROS 2 Jazzy: its numpy and scipy, with the Jazzy rclpy wheels.
NOBLE := .venv-noble
NOBLE_STAMP := $(NOBLE)/.installed-stamp

$(STAMP): setup.py setup.cfg package.xml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[ros,plot,test,fleet,foxglove]'
	touch $(STAMP)

$(NOBLE_STAMP): setup.py setup.cfg package.xml .ci/noble-constraints.txt
	test -x $(NOBLE)/bin/python || $(PYTHON) -m venv $(NOBLE)
	$(NOBLE)/bin/python -m pip install --quiet --disable-pip-version-check -c .ci/noble-constraints.txt -e '.[ros,plot,test,fleet,foxglove]'
	touch $(NOBLE_STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/carbody-monitor demo --out $(OUT)

test: $(STAMP)
	$(PY) -m ruff check carbody_monitor sim_node test bench
	$(PY) -m mypy
	$(PY) -m pytest -q -m "not slow"

test-noble: $(NOBLE_STAMP)
	$(NOBLE)/bin/python -c "import numpy, scipy; print('noble lane: numpy', numpy.__version__, 'scipy', scipy.__version__)"
	$(NOBLE)/bin/python -m pytest -q -p no:cacheprovider -m "not slow"

# long runs (minutes; not in CI): three demos at once beside a busy loop, ...
test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

# config/<node>.yaml and the README's parameter tables, made from the parameter declarations
params: $(STAMP)
	$(PY) -m carbody_monitor.nodes.param_files

# the package byte-compiled first, as pip and colcon install it: the benchmarks' processes then start as a user's
# do, and as the baselines' libraries do, where PYTHONDONTWRITEBYTECODE keeps an editable checkout uncompiled
bench: $(STAMP)
	$(PY) -m compileall -q carbody_monitor sim_node
	$(PY) bench/run_all.py

clean:
	rm -rf $(VENV) $(NOBLE) $(OUT) build *.egg-info
